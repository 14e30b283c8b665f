"""The CNN's training data (issue 16 §1): generated scenes, rectangles labeled by the simulator.

For each scene index ``i`` of a run:

1. ``generate_scene`` makes a scene of the run's kind from ``(seed, i)`` (catalogue
   objects only: ``random_urdfs`` 000–499 and the named objects);
2. :func:`core.cnn.sampling.sample_scene` draws rectangles on every object's mask
   from ``default_rng([seed, i, 1])``;
3. each rectangle becomes a top-down grasp (:mod:`core.cnn.mapping`: centre, angle,
   opening = its width, finger size = its height) and is executed ``trials`` times on
   the floating two-finger Panda hand, each trial under its own seeded perturbation
   (:mod:`sim.perturb`, as ``simlabel`` does). The labels are the Panda
   hand's: a rectangle's two long sides are where two fingers go;
4. a rectangle is *positive* when its success fraction is at least
   ``positive_fraction``, else negative;
5. the image is written in Cornell format (``pcdNNNNr.png``, ``pcdNNNNd.tiff``,
   ``cpos`` / ``cneg``; :mod:`core.cnn.cornell`) with a ``pcdNNNNmeta.json`` beside it:
   scene name, kind, objects, camera, each rectangle's success fraction and reasons.

A run resumes: images whose meta file exists are skipped. Each scene depends only
on (config, index), so any number of workers writes the same files.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.cnn.sampling import SamplingConfig
from sim.backends import Backend
from sim.perturb import PerturbationConfig

META_SUFFIX = "meta.json"
DATASET_FORMAT = "grasplab.cnn_dataset/1"
MANIFEST = "manifest.json"


@dataclass(frozen=True)
class RectLabelConfig:
    """One data-generation run.

    Attributes:
        kind: scene kind (``single`` | ``packed`` | ``pile``).
        count: scenes.
        start_index: index of the first scene.
        seed: base seed of the scenes, the rectangles and the perturbations.
        trials: perturbed floating-hand trials per rectangle.
        positive_fraction: success fraction from which a rectangle is positive.
        workers: local worker processes (1 = this process).
        sampling: how rectangles are drawn.
        perturbation: pose and friction noise of each trial.
    """

    kind: str = "single"
    count: int = 10
    start_index: int = 0
    seed: int = 0
    trials: int = 2
    positive_fraction: float = 1.0
    workers: int = 1
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)

    def __post_init__(self) -> None:
        if self.kind not in ("single", "packed", "pile"):
            raise ValueError(f"RectLabelConfig.kind: expected single, packed or pile, got {self.kind!r}")
        for name in ("count", "trials", "workers"):
            if getattr(self, name) < 1:
                raise ValueError(f"RectLabelConfig.{name}: expected at least 1, got {getattr(self, name)}")
        if self.start_index < 0:
            raise ValueError(f"RectLabelConfig.start_index: expected >= 0, got {self.start_index}")
        if not 0.0 < self.positive_fraction <= 1.0:
            raise ValueError(f"RectLabelConfig.positive_fraction: expected (0, 1], got {self.positive_fraction}")


def image_stem(kind: str, index: int) -> str:
    """The Cornell stem of scene ``index`` of a kind: ``pcd`` + a kind digit + 4 digits."""
    digit = {"single": 1, "packed": 2, "pile": 3}[kind]
    return f"pcd{digit}{index:04d}"


def rectangle_key(rect_params: np.ndarray) -> str:
    """Trial-seed key of one rectangle (x, y, θ, h, w): its rounded parameters."""
    x, y, theta, h, w = (float(v) for v in rect_params)
    return f"rect:{x:.1f},{y:.1f},{np.rad2deg(theta):.1f},{h:.1f},{w:.1f}"


def label_rectangles(scene: Any, config: RectLabelConfig, index: int) -> tuple[Any, np.ndarray, np.ndarray, list[list[str]]]:
    """Sample rectangles on a scene's object masks and sim-label each (steps 2-4 of the module docstring).

    Rectangles come from ``default_rng([config.seed, index, 1])``; each runs ``config.trials``
    perturbed floating-hand trials in the scene's world (its ``objects`` and ``segmentation``).

    Returns:
        (rectangles, (N,) owner object ids, (N,) success fractions, per rectangle its trials' reasons).
    """
    from core.cnn.mapping import rectangles_to_grasps
    from core.cnn.sampling import sample_scene
    from sim.execute import execute_grasp
    from sim.perturb import trial_perturbation
    from sim.world import build_world

    rng = np.random.default_rng([config.seed, index, 1])
    rects, owners = sample_scene(scene.segmentation, config.sampling, rng)
    grasps = rectangles_to_grasps(scene, rects)
    fractions, reasons = [], []
    with build_world(scene) as world:
        for i, params in enumerate(rects.params()):
            key = rectangle_key(params)
            trial_reasons = []
            for trial in range(config.trials):
                p = trial_perturbation(config.seed, scene.name, key, trial, config.perturbation)
                outcome = execute_grasp(
                    world, p.apply(grasps.T_world_grasp[i]), float(grasps.width[i]),
                    mode="floating", seed=config.seed, friction_scale=p.friction_scale,
                )
                trial_reasons.append(outcome.reason)
            fractions.append(sum(r == "success" for r in trial_reasons) / config.trials)
            reasons.append(trial_reasons)
    return rects, owners, np.asarray(fractions, dtype=np.float64), reasons


def label_one_scene(config: RectLabelConfig, index: int) -> tuple[Any, dict[str, Any]]:
    """Generate scene ``index``, sample and sim-label its rectangles (runs in a worker).

    Returns:
        The ``CornellImage`` and its meta dict (JSON-ready).
    """
    from core.cnn.cornell import CornellImage
    from sim.bullet import stdout_to_stderr
    from sim.scenegen import SceneGenConfig, generate_scene

    with stdout_to_stderr():
        scene = generate_scene(SceneGenConfig(kind=config.kind), seed=config.seed, index=index)
        rects, owners, fraction, reasons = label_rectangles(scene, config, index)
    positive = fraction >= config.positive_fraction - 1e-9
    stem = image_stem(config.kind, index)
    image = CornellImage(stem, scene.rgb, scene.depth, rects.subset(positive), rects.subset(~positive))
    meta = {
        "image": stem,
        "scene": scene.name,
        "kind": config.kind,
        "seed": config.seed,
        "index": index,
        "objects": [{"id": o.id, "urdf": o.urdf, "scale": o.scale} for o in scene.objects],
        "K": scene.K.tolist(),
        "T_world_cam": scene.T_world_cam.tolist(),
        "table_z": scene.table_z,
        "rectangles": {
            "params": np.round(rects.params(), 4).tolist(),
            "object": owners.tolist(),
            "success_fraction": fraction.tolist(),
            "positive": positive.tolist(),
            "reasons": reasons,
        },
    }
    return image, meta


def generate_dataset(out_dir: str | os.PathLike[str], config: RectLabelConfig) -> dict[str, Any]:
    """Write ``config.count`` sim-labeled Cornell images into ``out_dir`` (resumes).

    Returns:
        A JSON-ready summary: images written and skipped, rectangles, positives, seconds.
    """
    from tqdm import tqdm

    from core.cnn.cornell import write_image

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    indices = range(config.start_index, config.start_index + config.count)
    todo = [i for i in indices if not (out / f"{image_stem(config.kind, i)}{META_SUFFIX}").is_file()]
    started = time.perf_counter()
    written = rectangles = positives = 0
    with Backend(config.workers) as backend, tqdm(
        total=len(todo), desc=f"cnn generate {config.kind}", unit="scene", file=sys.stderr
    ) as bar:
        handles = [backend.submit(label_one_scene, config, i) for i in todo]
        for handle in handles:
            image, meta = backend.result(handle)
            write_image(out, image)
            meta["config"] = _config_dict(config)
            (out / f"{image.name}{META_SUFFIX}").write_text(json.dumps(meta) + "\n")
            written += 1
            rectangles += len(image.positives) + len(image.negatives)
            positives += len(image.positives)
            bar.update(1)
    return {
        "out": str(out), "kind": config.kind, "written": written, "skipped": config.count - len(todo),
        "rectangles": rectangles, "positives": positives,
        "seconds": round(time.perf_counter() - started, 1),
    }


def _config_dict(config: RectLabelConfig) -> dict[str, Any]:
    data = asdict(config)
    data.pop("workers")
    return json.loads(json.dumps(data))
