"""The CNN rectangle planner (seed 002) behind the planner interface of ``core.planners.base``.

``plan`` runs the trained network on the scene's RG-D image and turns its rectangles
(rounded to whole pixels and degrees) into top-down two-finger grasps
(:mod:`core.cnn.mapping`). Keys are ``cnn:u,v,θ,h,w``: the rounded centre (px), angle
(degrees, [-90, 90)), height and width (px) in the scene's image, so a key is a pure
function of the scene and the rectangle, and :meth:`CnnPlanner.features_for_keys`
rebuilds exactly the same grasp from it without the network.

Quality is the network's graspability (``grid`` head), its quality map at the peak (``dense``) or 1 (``direct``).
Grasps whose rectangle is wider than the gripper's stroke keep their rectangle and
get the opening clipped to the stroke and the ``TOO_WIDE`` prefilter code, so a
ranker puts them last.

This module does not import torch; the network is loaded on the first ``plan``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.cnn.mapping import MappingConfig, rectangles_to_grasps
from core.cnn.rectangles import Rectangles
from core.grasps import GraspSet, Prefilter
from core.planners.base import KEY_SEPARATOR, Progress
from core.scene import Scene

PLANNER_NAME = "cnn"
KEY_PREFIX = "cnn"
DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "models" / "cnn_grid.pt"
FEATURE_NAMES = (
    "rect_u", "rect_v", "rect_angle_deg", "rect_height_px", "rect_width_px",
    "opening_m", "finger_m", "z_top", "cnn_quality",
)
_MODELS: dict[str, Any] = {}  # path -> LoadedModel, per process
# torch threads for planning: a forward pass takes ~3 ms on one core and gains little from a
# second, while on a busy shared machine spinning threads multiply its wall time tenfold
# (benchmarks/bench_cnn.py measures both).
INFERENCE_THREADS = 1


def rectangle_keys(rects: Rectangles) -> npt.NDArray[np.str_]:
    """(N,) ``cnn:u,v,θ,h,w`` keys of rectangles with whole-pixel/degree parameters."""
    p = rects.params()
    rows = np.column_stack([p[:, :2], np.rad2deg(p[:, 2]), p[:, 3:]]).round().astype(int).tolist()  # Python ints
    return np.array([f"{KEY_PREFIX}{KEY_SEPARATOR}{x},{y},{t},{h},{w}" for x, y, t, h, w in rows], dtype=str)


def round_rectangles(rects: Rectangles) -> Rectangles:
    """Rectangles with centre, height and width rounded to px and the angle to whole degrees."""
    degrees = np.rint(np.rad2deg(rects.angle))
    degrees = np.where(degrees >= 90, degrees - 180, degrees)
    return Rectangles(np.rint(rects.centre), np.deg2rad(degrees), np.rint(rects.width), np.rint(rects.height))


def parse_key(key: str) -> tuple[int, int, int, int, int]:
    """(u, v, θ deg, h, w) of a ``cnn:`` key; ValueError naming the key if malformed."""
    prefix, _, rest = str(key).partition(KEY_SEPARATOR)
    parts = rest.split(",")
    try:
        if prefix != KEY_PREFIX or len(parts) != 5:
            raise ValueError
        u, v, t, h, w = (int(p) for p in parts)
    except ValueError:
        raise ValueError(f"key {key!r}: expected '{KEY_PREFIX}:u,v,θ,h,w' with integers") from None
    if not -90 <= t < 90 or h < 0 or w < 0:
        raise ValueError(f"key {key!r}: expected θ in [-90, 90) and sizes >= 0")
    return u, v, t, h, w


def rectangles_from_keys(keys: Sequence[str]) -> Rectangles:
    """The rectangles of ``cnn:`` keys."""
    rows = np.array([parse_key(k) for k in keys], dtype=np.float64).reshape(-1, 5)
    return Rectangles(rows[:, :2], np.deg2rad(rows[:, 2]), rows[:, 4], rows[:, 3])


def grasp_set(scene: Scene, rects: Rectangles, quality: npt.ArrayLike, mapping: MappingConfig) -> GraspSet:
    """The ``GraspSet`` of (already rounded) image rectangles with their quality."""
    quality = np.asarray(quality, dtype=np.float64).reshape(-1)
    if not len(rects):
        return GraspSet.empty(PLANNER_NAME, "two_finger", FEATURE_NAMES)
    mapped = rectangles_to_grasps(scene, rects, mapping)
    p = rects.params()
    features = np.column_stack(
        [p[:, 0], p[:, 1], np.rad2deg(p[:, 2]), p[:, 3], p[:, 4], mapped.opening_m, mapped.finger_m, mapped.z_top, quality]
    ).astype(np.float32)
    too_wide = mapped.opening_m > mapping.gripper.max_width
    return GraspSet(
        planner=PLANNER_NAME,
        kind="two_finger",
        keys=rectangle_keys(rects),
        T_world_grasp=mapped.T_world_grasp,
        width=mapped.width,
        contacts_world=mapped.contacts_world,
        contacts_px=mapped.contacts_px,
        features=features,
        feature_names=FEATURE_NAMES,
        quality=quality,
        scores=quality.copy(),
        prefilter=np.where(too_wide, Prefilter.TOO_WIDE, Prefilter.OK).astype(np.int8),
    )


def loaded_model(path: str | os.PathLike[str]) -> Any:
    """The model at ``path``, loaded once per process (imports torch)."""
    from core.cnn.inference import set_torch_threads
    from core.cnn.model_io import load_model

    key = str(Path(path).resolve())
    if key not in _MODELS:
        set_torch_threads(INFERENCE_THREADS)
        _MODELS[key] = load_model(path)
    return _MODELS[key]


def predict_rectangles(scene: Scene, model: Any, top: int | None = None) -> tuple[Rectangles, npt.NDArray[np.float64]]:
    """The network's rectangles on the scene's image (image px, rounded, unique), best first."""
    from core.cnn.inference import predict
    from core.cnn.preprocess import rgd_input

    x, window = rgd_input(scene.rgb, scene.depth, model.input)
    (rects, quality), = predict(model, x[None])
    rects = round_rectangles(window.to_image(rects))
    _, first = np.unique(rectangle_keys(rects), return_index=True)
    keep = np.sort(first)[: top if top is not None else None]
    return rects.subset(keep), quality[keep]


class CnnPlanner:
    """Seed 002's CNN grasp rectangles as top-down two-finger grasps.

    Args:
        model: a ``models/cnn_*.pt`` file; None = the shipped ``models/cnn_grid.pt``.
        top: keep at most this many rectangles (best first); None = all the head gives.
        mapping: how rectangles become grasps.
    """

    name = PLANNER_NAME
    key_prefix = KEY_PREFIX
    kind = "two_finger"

    def __init__(self, model: str | os.PathLike[str] | None = None, top: int | None = None,
                 mapping: MappingConfig | None = None):
        self.model_path = Path(model) if model is not None else DEFAULT_MODEL
        if top is not None and top < 1:
            raise ValueError(f"CnnPlanner.top: expected >= 1, got {top}")
        self.top = top
        self.mapping = mapping or MappingConfig()

    def plan(self, scene: Scene, seed: int = 0, progress: Progress | None = None) -> GraspSet:
        """The network's rectangles on ``scene`` as grasps (``seed`` is unused: inference is deterministic)."""
        if progress is not None:
            progress(0.0, "loading the CNN")
        model = loaded_model(self.model_path)
        if progress is not None:
            progress(0.3, "running the CNN")
        rects, quality = predict_rectangles(scene, model, self.top)
        grasps = grasp_set(scene, rects, quality, self.mapping)
        if progress is not None:
            progress(1.0, f"{len(grasps)} rectangles")
        return grasps

    def features_for_keys(self, scene: Scene, keys: Sequence[str]) -> GraspSet:
        """The grasps of exactly these ``cnn:`` keys, in order (quality NaN: not re-predicted)."""
        rects = rectangles_from_keys(keys)
        return grasp_set(scene, rects, np.full(len(rects), np.nan), self.mapping)
