"""Sim labels: run every prefiltered candidate under seeded perturbations, label 0/1/2.

For each scene the edge-pair planner proposes candidates; those whose prefilter
code is OK run ``trials`` floating-hand trials, each with its own perturbation
(:mod:`sim.perturb`). The success fraction ``f = successes / trials`` maps to a
``sim`` label by this rule:

==========================  =====  =======================
success fraction f          label  (5 trials)
==========================  =====  =======================
f >= ``good_fraction`` 0.8  2      4 or 5 successes
f >= ``fair_fraction`` 0.4  1      2 or 3 successes
otherwise                   0      0 or 1 success
==========================  =====  =======================

so a label 2 grasp survives nearly every perturbation, 1 survives some, and 0 is
a failure that a single lucky trial does not rescue.

Resume: keys that already have a ``sim`` label in the store are skipped. Labels
are written per finished chunk of candidates, so an interrupted run loses at most
the chunks in flight. Each trial's perturbation depends only on (seed, scene,
key, trial), so the labels are the same for any number of workers.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sim.backends import Backend
from sim.perturb import PerturbationConfig, trial_perturbation

logger = logging.getLogger(__name__)

SIM_SOURCE = "sim"
PLANNER = "edge_pairs"


@dataclass(frozen=True)
class SimLabelConfig:
    """Settings of a sim-labeling run.

    Attributes:
        trials: perturbed floating-mode trials per candidate.
        workers: local worker processes (1 runs in this process).
        ray_address: run on a Ray cluster (address, ``auto`` or ``local``) instead.
        seed: seed of the perturbations (and the planner's pair sample).
        labeler: labeler name written with every label.
        limit: at most this many candidates per scene, in rank order (None: all).
        good_fraction: success fraction from which the label is 2.
        fair_fraction: success fraction from which the label is 1.
        chunk_size: candidates per worker task (and per store write).
        perturbation: the pose and friction noise.
    """

    trials: int = 5
    workers: int = 1
    ray_address: str | None = None
    seed: int = 0
    labeler: str = "sim"
    limit: int | None = None
    good_fraction: float = 0.8
    fair_fraction: float = 0.4
    chunk_size: int = 8
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)

    def __post_init__(self) -> None:
        for name in ("trials", "workers", "chunk_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"SimLabelConfig.{name}: expected at least 1, got {getattr(self, name)}")
        if self.limit is not None and self.limit < 0:
            raise ValueError(f"SimLabelConfig.limit: expected >= 0, got {self.limit}")
        if not 0.0 <= self.fair_fraction <= self.good_fraction <= 1.0:
            raise ValueError(
                "SimLabelConfig.fair_fraction: expected 0 <= fair_fraction <= good_fraction <= 1, "
                f"got {self.fair_fraction} and {self.good_fraction}"
            )
        if not self.labeler:
            raise ValueError("SimLabelConfig.labeler: expected a non-empty name")


def label_from_fraction(fraction: float, config: SimLabelConfig | None = None) -> int:
    """The 0/1/2 sim label of a success fraction (see the module docstring)."""
    config = config or SimLabelConfig()
    if fraction >= config.good_fraction:
        return 2
    if fraction >= config.fair_fraction:
        return 1
    return 0


@dataclass(frozen=True)
class CandidateTrials:
    """The trials of one candidate.

    Attributes:
        key: the candidate key.
        successes: successful trials.
        reasons: the reason of each trial, in trial order.
    """

    key: str
    successes: int
    reasons: tuple[str, ...]


# ---------------------------------------------------------------------- worker side

_WORLDS: dict[str, Any] = {}  # per process: scene path -> World (one at a time)


def _world_for(scene_path: str) -> Any:
    from core.scene_io import load_any
    from sim.world import build_world

    if scene_path not in _WORLDS:
        for old in _WORLDS.values():
            old.close()
        _WORLDS.clear()
        scene = load_any(scene_path)
        folder = Path(scene_path) if Path(scene_path).is_dir() else None
        _WORLDS[scene_path] = build_world(scene, scene_dir=folder)
    return _WORLDS[scene_path]


def run_candidate_trials(
    scene_path: str,
    scene_name: str,
    candidates: list[tuple[str, npt.NDArray[np.float64], float]],
    config: SimLabelConfig,
) -> list[CandidateTrials]:
    """Run every trial of some candidates of one scene (in a worker or in-process).

    Args:
        scene_path: the scene (folder, .npz or shipped name), loaded once per process.
        scene_name: the scene's name (part of every trial's seed).
        candidates: (key, T_world_grasp (4, 4), width m) triples.
        config: the run's settings.
    """
    from sim.bullet import stdout_to_stderr
    from sim.execute import execute_grasp

    results = []
    with stdout_to_stderr():
        world = _world_for(scene_path)
        for key, T_world_grasp, width in candidates:
            reasons = []
            for trial in range(config.trials):
                perturbation = trial_perturbation(config.seed, scene_name, key, trial, config.perturbation)
                outcome = execute_grasp(
                    world,
                    perturbation.apply(T_world_grasp),
                    width,
                    mode="floating",
                    seed=config.seed,
                    friction_scale=perturbation.friction_scale,
                )
                reasons.append(outcome.reason)
            results.append(CandidateTrials(key, sum(r == "success" for r in reasons), tuple(reasons)))
    return results


# ---------------------------------------------------------------------- driver side


def _chunks(items: list[Any], size: int) -> Iterator[list[Any]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]


def simlabel_scenes(scenes: list[str], db: str | os.PathLike[str], config: SimLabelConfig | None = None) -> dict[str, Any]:
    """Sim-label the prefiltered candidates of every scene into the label store ``db``.

    Args:
        scenes: scene folders, native .npz files or shipped scene names.
        db: the label store file (created if missing).
        config: the run's settings.

    Returns:
        A JSON-ready summary: per scene, the candidates, how many were skipped as
        already sim-labeled, how many were labeled, and the label counts.
    """
    from core.grasps import Prefilter
    from core.planners.edge_pairs import PLANNER_NAME, plan
    from core.scene_io import load_any, resolve_scene, scene_identity
    from labeling.store import LabelStore

    config = config or SimLabelConfig()
    if not scenes:
        raise ValueError("simlabel: scenes: expected at least one scene")
    summary: dict[str, Any] = {"db": str(db), "trials": config.trials, "workers": config.workers, "scenes": []}
    started = time.perf_counter()
    backend = Backend(config.workers, config.ray_address)
    try:
        with LabelStore(db) as store:
            for scene_arg in scenes:
                path = resolve_scene(scene_arg)
                scene = load_any(scene_arg)
                grasps = plan(scene, seed=config.seed)
                store.register_identity(scene_identity(scene, path=path))
                store.add_candidates(scene.name, PLANNER_NAME, grasps)
                order = [i for i in grasps.order() if grasps.prefilter[i] == Prefilter.OK]
                if config.limit is not None:
                    order = order[: config.limit]
                todo = [
                    i for i in order if SIM_SOURCE not in store.label_sources(scene.name, str(grasps.keys[i]))
                ]
                candidates = [(str(grasps.keys[i]), grasps.T_world_grasp[i], float(grasps.width[i])) for i in todo]
                counts = _label_scene(store, str(path), scene.name, candidates, config, backend)
                summary["scenes"].append(
                    {
                        "scene": scene.name,
                        "candidates": len(grasps),
                        "prefilter_ok": int(np.sum(grasps.prefilter == Prefilter.OK)),
                        "selected": len(order),
                        "skipped_already_labeled": len(order) - len(todo),
                        "labeled": sum(counts.values()),
                        "labels": {str(k): v for k, v in sorted(counts.items())},
                    }
                )
    finally:
        backend.close()
        for world in _WORLDS.values():
            world.close()
        _WORLDS.clear()
    summary["seconds"] = round(time.perf_counter() - started, 3)
    return summary


def _label_scene(
    store: Any,
    scene_path: str,
    scene_name: str,
    candidates: list[tuple[str, npt.NDArray[np.float64], float]],
    config: SimLabelConfig,
    backend: Backend,
) -> dict[int, int]:
    from tqdm import tqdm

    counts = {0: 0, 1: 0, 2: 0}
    chunks = list(_chunks(candidates, config.chunk_size))
    handles = [backend.submit(run_candidate_trials, scene_path, scene_name, chunk, config) for chunk in chunks]
    results = (backend.result(handle) for handle in handles)
    with tqdm(total=len(candidates), desc=f"simlabel {scene_name}", unit="grasp", file=sys.stderr) as bar:
        for chunk_results in results:
            labels = {
                trials.key: label_from_fraction(trials.successes / config.trials, config)
                for trials in chunk_results
            }
            store.label_many(scene_name, labels, config.labeler, source=SIM_SOURCE)
            for value in labels.values():
                counts[value] += 1
            bar.update(len(chunk_results))
    return counts
