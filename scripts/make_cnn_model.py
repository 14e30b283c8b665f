"""Build the shipped CNN grasp-rectangle model from scratch (``make cnn-model``).

1. Generate sim-labeled Cornell images (``sim.rectlabel``; objects 000-499 only):
   ``--single`` single-object scenes and ``--packed`` packed scenes, seed ``--seed``,
   into ``BUILD/data`` (a rerun resumes);
2. train the grid head on their ``train`` split (``core.cnn.train``; held out by
   object and by scene), checkpoints into ``BUILD/checkpoints``;
3. write ``models/cnn_grid.pt`` (a few hundred kB), ``BUILD/train_report.json`` and
   the data card ``docs/cnn/data_card.md``.

Everything is seeded: the same options on the same machine and thread count give the
same files. The rectangle metric beside the baselines is a separate, slower step:
``grasplab cnn evaluate BUILD/data`` (docs/cnn/README.md).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import tyro

from core.cnn.network import NetworkConfig
from core.cnn.train import TrainConfig
from sim.rectlabel import RectLabelConfig, generate_dataset, image_stem

REPO = Path(__file__).resolve().parents[1]
DEFAULT_BUILD = REPO / "build" / "cnn"
DEFAULT_MODEL = REPO / "models" / "cnn_grid.pt"
DEFAULT_CARD = REPO / "docs" / "cnn" / "data_card.md"


def data_card(counts: dict[str, dict[str, int]], command: str, generation: list[dict], seconds: float) -> str:
    """The data card's markdown: counts per split and the command that regenerates the set."""
    total = {key: sum(split[key] for split in counts.values()) for key in ("images", "positives", "negatives")}
    lines = [
        "# CNN training data (generated, sim-labeled)",
        "",
        "Scenes from `grasplab generate`'s scene generator (`sim.scenegen`; objects from",
        "`pybullet_data` `random_urdfs/000`-`499` and the named catalogue objects only, never 500-999),",
        "one top-down camera image each (640x480, the generator's oblique camera, sensor noise on).",
        "On each object's mask, rectangles at uniform angles: 80 % centred on the mask's chord",
        "along the closing axis with the chord plus a 10-50 px margin as the width, 20 % at the",
        "drawn pixel with a uniform 10-120 px width; heights 14-26 px. Each rectangle becomes a",
        "top-down Panda grasp (centre, angle, opening = width; `core.cnn.mapping`) and runs",
        "on the floating hand in 2 trials, each under its own seeded pose and friction",
        "perturbation (`sim.perturb`); **positive = both trials lift the object**, else negative.",
        "",
        "Files: Cornell layout (`pcdNNNNr.png`, `pcdNNNNd.tiff` metres, `pcdNNNNcpos.txt`,",
        "`pcdNNNNcneg.txt`) plus `pcdNNNNmeta.json` (scene, objects, camera, per-rectangle",
        "success fraction and outcome reasons). Stems: `pcd1NNNN` single, `pcd2NNNN` packed.",
        "",
        "Splits (a pure function of names, `core.cnn.dataset.split_of`): `test_object` = images",
        "showing an object with `crc32(urdf) % 10 == 0`; `test_image` = of the rest, scenes with",
        "`crc32(scene) % 10 == 0` (held out by scene); `train` = the rest.",
        "",
        "| split | images | scenes | positive rectangles | negative rectangles |",
        "|---|---:|---:|---:|---:|",
    ]
    for split, c in counts.items():
        lines.append(f"| {split} | {c['images']} | {c['scenes']} | {c['positives']} | {c['negatives']} |")
    lines.append(f"| **all** | {total['images']} | {total['images']} | {total['positives']} | {total['negatives']} |")
    lines += ["", "Generation runs:", ""]
    lines += [f"- {g['kind']}: {g['written']} written, {g['skipped']} resumed, {g['seconds']} s" for g in generation]
    lines += [
        "",
        f"Regenerate (data, model and this card; {seconds / 60:.1f} min on this run's machine):",
        "",
        "```",
        command,
        "```",
        "",
    ]
    return "\n".join(lines)


def main(
    single: int = 200,
    packed: int = 20,
    seed: int = 0,
    trials: int = 2,
    workers: int = 2,
    epochs: int = 60,
    threads: int = 1,
    build: Path = DEFAULT_BUILD,
    out: Path = DEFAULT_MODEL,
    card: Path = DEFAULT_CARD,
    progress: bool = True,
) -> None:
    """Generate the data, train the grid network, write the model and the data card.

    Args:
        single: single-object scenes.
        packed: packed scenes (3-6 objects).
        seed: seeds the scenes, the rectangles, the perturbations and the training.
        trials: perturbed trials per rectangle.
        workers: local worker processes for the sim labels.
        epochs: training epochs.
        threads: torch threads (0 = every core). One by default: the weights then depend
            on no machine's core count, and on a shared machine a second thread spins
            more than it helps (the sim labels use both cores).
        build: working folder (data, checkpoints, report).
        out: the model file.
        card: the data card to write.
        progress: progress bars on stderr.
    """
    from core.cnn.dataset import load_dataset
    from core.cnn.train import train

    started = time.perf_counter()
    data_dir = build / "data"
    generation, stems = [], []
    for kind, count in (("single", single), ("packed", packed)):
        if count > 0:
            config = RectLabelConfig(kind=kind, count=count, seed=seed, trials=trials, workers=workers)
            generation.append(generate_dataset(data_dir, config))
            stems += [image_stem(kind, i) for i in range(count)]
    dataset = load_dataset(data_dir, stems=stems)
    config = TrainConfig(network=NetworkConfig(head="grid"), epochs=epochs, seed=seed, threads=threads)
    config = replace(config, checkpoint_every=max(1, epochs // 4))
    _, report = train(dataset, config, out=out, checkpoint_dir=build / "checkpoints", progress=progress)
    seconds = time.perf_counter() - started
    report.update(generation=generation, total_seconds=round(seconds, 1), model=str(out))
    (build / "train_report.json").write_text(json.dumps(report, indent=1) + "\n")
    command = (f"make cnn-model   # = python scripts/make_cnn_model.py --single {single} --packed {packed} "
               f"--seed {seed} --trials {trials} --epochs {epochs} --workers {workers} --threads {threads}")
    card.parent.mkdir(parents=True, exist_ok=True)
    card.write_text(data_card(dataset.counts(), command, generation, seconds))
    print(json.dumps({"model": str(out), "card": str(card), "seconds": round(seconds, 1),
                      "rectangle_metric": report["rectangle_metric"]}, indent=1))


if __name__ == "__main__":
    tyro.cli(main)
