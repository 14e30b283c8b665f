"""Estimate how long ``make cnn-model`` takes on 2 idle cores, from the CPU time of a reduced run.

``make cnn-model`` (``scripts/make_cnn_model.py``) has three stages: sim labels of
``--single`` single-object and ``--packed`` packed scenes (``sim.rectlabel``, ``--workers``
processes), then training (``core.cnn.train``, one torch thread, serial). This measures, in
this process, the CPU time (``time.process_time``) of labeling a few scenes of each kind and
of a few training epochs on an existing data folder, and scales them to the full build:

    labels = (single · cpu_single + packed · cpu_packed) / workers + worker start-up
    training = epochs · cpu_epoch (one thread)

CPU time is what a stage costs whatever else the machine runs (a loaded machine inflates
it a little through shared caches), so the estimate is for idle cores; it is an estimate,
not a measured full build. Prints JSON.

Run: ``nice -n 5 .venv/bin/python scripts/estimate_cnn_model_time.py --data build/cnn/data``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import tyro

REPO = Path(__file__).resolve().parents[1]
WORKER_START_S = 5.0  # s CPU to spawn a label worker (imports numpy, pybullet, OpenCV)


def _cpu(fn) -> float:
    started = time.process_time()
    fn()
    return time.process_time() - started


def main(
    data: Path = REPO / "build" / "cnn" / "data",
    single_scenes: int = 3,
    packed_scenes: int = 1,
    train_epochs: int = 2,
    single: int = 200,
    packed: int = 20,
    epochs: int = 60,
    workers: int = 2,
    seed: int = 0,
) -> None:
    """Measure the stages on a reduced run and scale them to ``make cnn-model``'s defaults.

    Args:
        data: an existing Cornell folder to time the training epochs on (``make cnn-model``'s).
        single_scenes: single-object scenes labeled here (indices past the shipped set's 200).
        packed_scenes: packed scenes labeled here (indices past the shipped set's 20).
        train_epochs: training epochs timed here.
        single: single scenes of the full build.
        packed: packed scenes of the full build.
        epochs: epochs of the full build.
        workers: label workers of the full build.
        seed: the build's seed.
    """
    from core.cnn.dataset import load_dataset
    from core.cnn.network import NetworkConfig
    from core.cnn.train import TrainConfig, train
    from sim.rectlabel import RectLabelConfig, label_one_scene

    per_scene = {}
    for kind, count, start in (("single", single_scenes, single), ("packed", packed_scenes, packed)):
        config = RectLabelConfig(kind=kind, count=1, seed=seed, trials=2, workers=1)
        label_one_scene(config, start + 100)  # warm-up: imports, the first world
        seconds = [_cpu(lambda c=config, i=start + i: label_one_scene(c, i)) for i in range(count)]
        per_scene[kind] = sum(seconds) / len(seconds)
    dataset = load_dataset(data)
    n_images = sum(c["images"] for c in dataset.counts().values())
    config = TrainConfig(network=NetworkConfig(head="grid"), epochs=train_epochs, seed=seed, threads=1)
    train_cpu = _cpu(lambda: train(dataset, config, progress=False))
    per_epoch = train_cpu / train_epochs  # (includes the final rectangle-metric pass once)
    labels_s = (single * per_scene["single"] + packed * per_scene["packed"]) / workers + WORKER_START_S
    training_s = epochs * per_epoch
    print(json.dumps({
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg()[0],
        "measured_cpu_s": {"single_scene": round(per_scene["single"], 2), "packed_scene": round(per_scene["packed"], 2),
                           "train_epoch": round(per_epoch, 2), "train_images": n_images},
        "estimate_idle_2_cores_min": {"labels": round(labels_s / 60, 1), "training": round(training_s / 60, 1),
                                      "total": round((labels_s + training_s) / 60, 1)},
        "full_build": {"single": single, "packed": packed, "epochs": epochs, "workers": workers},
        "note": "an estimate from CPU time of a reduced run, not a measured full build",
    }, indent=1))


if __name__ == "__main__":
    tyro.cli(main)
