"""`grasplab cnn ...`: seed 002's CNN grasp rectangles: data, training, the rectangle metric.

- ``cnn generate OUT``: sim-labeled Cornell-format images of generated scenes
  (``sim.rectlabel``);
- ``cnn stats DATA``: read every file of a Cornell folder (generated or the real
  set) and print its counts per split (the data card's numbers);
- ``cnn train DATA``: train the network (``core.cnn.train``), seeded, with a
  progress bar and checkpoints;
- ``cnn evaluate DATA``: the rectangle metric on the held-out splits beside the
  baselines (``core.cnn.evaluation``);
- ``cnn export SCENE... OUT``: scene folders to Cornell files, with the CNN's
  rectangles (or none) as the positives;
- ``cnn sim``: every planner's top-1 on the same generated scenes, run on the
  two-finger and the three-finger hand (``sim.cnn_eval``);
- ``cnn label SCENE``: sim-label rectangles on a scene folder's objects and write them
  beside its ``scene.json`` as ``cpos.txt`` / ``cneg.txt``, which the browser's Images
  panel shows beside the CNN's rectangles.

Stdout carries only the JSON result; progress goes to stderr. torch is imported only
inside the commands that need it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Literal

from tyro.conf import Positional, arg

from core.errors import GraspLabError

_DEFAULT_MODEL = "models/cnn_grid.pt"


def generate(
    out_dir: Positional[Annotated[Path, arg(metavar="OUT_DIR")]],
    kind: Literal["single", "packed", "pile"] = "single",
    count: int = 10,
    seed: int = 0,
    start_index: int = 0,
    trials: int = 2,
    per_object: int = 24,
    workers: int = 1,
) -> int:
    """Generate scenes, sample rectangles on their objects, label them in sim, write Cornell files.

    Args:
        out_dir: the Cornell folder (created; a rerun resumes: written images are skipped).
        kind: scene kind: single, packed or pile (objects 000-499 only).
        count: scenes.
        seed: base seed of the scenes, rectangles and perturbations.
        start_index: index of the first scene.
        trials: perturbed floating-hand trials per rectangle (positive = all succeed).
        per_object: rectangles sampled per object.
        workers: local worker processes.
    """
    from dataclasses import replace

    from sim.rectlabel import RectLabelConfig, generate_dataset

    try:
        base = RectLabelConfig(kind=kind, count=count, seed=seed, start_index=start_index, trials=trials,
                               workers=workers)
        config = replace(base, sampling=replace(base.sampling, per_object=per_object))
    except ValueError as exc:
        raise GraspLabError(f"cnn generate: {exc}") from None
    summary = generate_dataset(out_dir, config)
    print(json.dumps(summary, indent=1))
    return 0


def stats(data: Positional[Annotated[Path, arg(metavar="DATA")]]) -> int:
    """Read every image and rectangle file of a Cornell folder; print counts per split.

    Args:
        data: a Cornell folder (pcdNNNNr.png, pcdNNNNd.tiff or pcdNNNN.txt, cpos/cneg).
    """
    from core.cnn.dataset import load_dataset

    print(json.dumps({"folder": str(data), "splits": load_dataset(data).counts()}, indent=1))
    return 0


def train(
    data: Positional[Annotated[Path, arg(metavar="DATA")]],
    out: Path = Path(_DEFAULT_MODEL),
    head: Literal["grid", "direct", "dense"] = "grid",
    epochs: int = 60,
    batch_size: int = 16,
    learning_rate: float = 2e-3,
    seed: int = 0,
    threads: int = 0,
    checkpoints: Path | None = None,
    checkpoint_every: int = 10,
    report: Path | None = None,
    no_augment: bool = False,
    progress: bool = True,
) -> int:
    """Train the grasp network on a Cornell folder's train split (held out by scene and object).

    Args:
        data: the Cornell folder (``cnn generate`` or the real Cornell set).
        out: the model file to write.
        head: grid (one rectangle per cell with a graspability), direct (the seed's one rectangle) or dense (per-pixel maps, GG-CNN).
        epochs: passes over the training split.
        batch_size: images per step.
        learning_rate: Adam's initial rate (cosine decay).
        seed: seeds the weights, the order and the augmentation.
        threads: torch CPU threads (0 = every core); the same count gives the same weights.
        checkpoints: write a checkpoint into this folder every CHECKPOINT_EVERY epochs.
        checkpoint_every: epochs between checkpoints.
        report: also write the training report JSON here.
        no_augment: train without rotation / shift / mirror augmentation.
        progress: show the progress bar on stderr.
    """
    from core.cnn.dataset import load_dataset
    from core.cnn.network import NetworkConfig
    from core.cnn.train import TrainConfig
    from core.cnn.train import train as train_network

    try:
        config = TrainConfig(
            network=NetworkConfig(head=head), epochs=epochs, batch_size=batch_size, learning_rate=learning_rate,
            seed=seed, augment=not no_augment, checkpoint_every=checkpoint_every, threads=threads,
        )
    except ValueError as exc:
        raise GraspLabError(f"cnn train: {exc}") from None
    dataset = load_dataset(data)
    _, result = train_network(dataset, config, out=out, checkpoint_dir=checkpoints, progress=progress)
    result["model"] = str(out)
    if report is not None:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0


def evaluate(
    data: Positional[Annotated[Path, arg(metavar="DATA")]],
    model: Path | None = Path(_DEFAULT_MODEL),
    split: tuple[Literal["train", "test_image", "test_object"], ...] = ("test_image", "test_object"),
    seed: int = 0,
    baselines: bool = True,
    out: Path | None = None,
) -> int:
    """The Cornell rectangle metric (IoU > 25 %, angle < 30°) of the top-1 rectangle per held-out image.

    Args:
        data: the Cornell folder.
        model: the model file (the shipped one by default).
        split: which splits to report.
        seed: seeds the random baseline.
        baselines: also score the random-rectangle-on-the-mask and the edge-pair baselines.
        out: also write the report JSON here.
    """
    from core.cnn.dataset import load_dataset
    from core.cnn.evaluation import rectangle_report
    from core.cnn.model_io import load_model

    loaded = load_model(model) if model is not None else None
    dataset = load_dataset(data, loaded.input if loaded is not None else None)
    with _quiet_stdout():
        result = rectangle_report(dataset, loaded, seed=seed, splits=tuple(split), baselines=baselines)
    result["model"] = str(model) if model is not None else None
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0


def export(
    scenes: Positional[Annotated[tuple[str, ...], arg(metavar="SCENE...")]],
    out: Path = Path("cornell_out"),
    model: Path | None = None,
    top: int = 5,
) -> int:
    """Write scene folders as Cornell files (pcdNNNNr.png, pcdNNNNd.tiff, cpos.txt, cneg.txt).

    Args:
        scenes: scene folders, .npz files or shipped scene names.
        out: the Cornell folder.
        model: write this model's TOP rectangles as the positives (none: empty cpos files).
        top: rectangles per image from the model.
    """
    from core.cnn.cornell import CornellImage, write_image
    from core.cnn.rectangles import Rectangles
    from core.scene_io import load_any

    written = []
    for number, name in enumerate(scenes):
        scene = load_any(name)
        positives = Rectangles.empty()
        if model is not None:
            from core.cnn.planner import loaded_model, predict_rectangles

            positives, _ = predict_rectangles(scene, loaded_model(model), top)
        image = CornellImage(f"pcd{number:04d}", scene.rgb, scene.depth, positives, Rectangles.empty())
        written.append({"scene": scene.name, "image": str(write_image(out, image)), "positives": len(positives)})
    print(json.dumps({"out": str(out), "images": written}, indent=1))
    return 0


def sim(
    kind: Literal["single", "packed", "pile"] = "single",
    rounds: int = 20,
    seed: int = 1,
    planner: tuple[str, ...] = ("cnn", "edge_pairs", "centre_point"),
    hand: tuple[Literal["two_finger", "three_finger"], ...] = ("two_finger", "three_finger"),
    out: Path | None = None,
) -> int:
    """Each planner's top-1 grasp on the same generated scenes, run floating on each hand (seed 002's test).

    Args:
        kind: scene kind: single (one object) or packed / pile (clutter).
        rounds: scenes.
        seed: base seed of the scenes and the perturbations (the training data is seed 0).
        planner: registered planners to compare (their own scores; edge pairs: the heuristic).
        hand: two_finger (the Panda hand) and/or three_finger (the underactuated hand).
        out: also write the report JSON (with one row per round, planner and hand) here.
    """
    from sim.cnn_eval import CnnSimConfig, compare_in_sim

    try:
        config = CnnSimConfig(kind=kind, rounds=rounds, seed=seed, planners=tuple(planner), hands=tuple(hand))
    except ValueError as exc:
        raise GraspLabError(f"cnn sim: {exc}") from None
    result = compare_in_sim(config)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=1))
    return 0


def label(
    scene: Positional[Annotated[str, arg(metavar="SCENE")]],
    out: Path | None = None,
    seed: int = 0,
    trials: int = 2,
    per_object: int = 24,
) -> int:
    """Sim-label rectangles on a scene's objects; write cpos.txt (positives) and cneg.txt into its folder.

    Rectangles are sampled on each object's mask as for the training data (``cnn generate``)
    and each runs TRIALS perturbed trials on the floating Panda hand; positive = every trial
    lifts the object. The browser's Images panel draws them beside the CNN's rectangles.

    Args:
        scene: a scene folder (with segmentation.png and objects) or a shipped scene name.
        out: the folder to write the two files into (default: the scene folder itself).
        seed: seeds the rectangles and the perturbations.
        trials: perturbed floating-hand trials per rectangle.
        per_object: rectangles sampled per object.
    """
    from dataclasses import replace

    from app.rect_overlay import NEGATIVE_FILE, POSITIVE_FILE
    from core.cnn.cornell import write_rectangles
    from core.scene_io import load_any, resolve_scene
    from sim.bullet import stdout_to_stderr
    from sim.rectlabel import RectLabelConfig, label_rectangles

    try:
        base = RectLabelConfig(seed=seed, trials=trials)
        config = replace(base, sampling=replace(base.sampling, per_object=per_object))
    except ValueError as exc:
        raise GraspLabError(f"cnn label: {exc}") from None
    loaded = load_any(scene)
    folder = out if out is not None else resolve_scene(scene)
    if not folder.is_dir() and out is None:
        raise GraspLabError(f"cnn label: {folder}: not a scene folder; give --out FOLDER")
    if loaded.segmentation is None or not loaded.objects:
        raise GraspLabError(f"cnn label: {scene}: segmentation/objects: the scene needs both to be simulated")
    with stdout_to_stderr():
        rects, _, fraction, _ = label_rectangles(loaded, config, 0)
    positive = fraction >= config.positive_fraction - 1e-9
    folder.mkdir(parents=True, exist_ok=True)
    write_rectangles(folder / POSITIVE_FILE, rects.subset(positive))
    write_rectangles(folder / NEGATIVE_FILE, rects.subset(~positive))
    print(json.dumps({"scene": loaded.name, "folder": str(folder), "rectangles": len(rects),
                      "positives": int(positive.sum()), "negatives": int((~positive).sum())}, indent=1))
    return 0


class _quiet_stdout:
    """Send stdout to stderr for a block (the edge-pair baseline may import pybullet-free code that prints)."""

    def __enter__(self) -> None:
        self._stdout = sys.stdout
        sys.stdout = sys.stderr

    def __exit__(self, *exc: object) -> None:
        sys.stdout = self._stdout
