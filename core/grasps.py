"""Grasp records: the gripper description and the struct-of-arrays ``GraspSet``.

``GraspSet`` is the one record that carries candidates between every layer
(DESIGN.md): one array per field over all N candidates, so the app can draw it
as one batched node and the ranker can read ``features`` as ``X``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, fields
from enum import IntEnum
from pathlib import Path

import numpy as np
import numpy.typing as npt

GRIPPER_KINDS = ("two_finger", "suction", "three_finger")

# Weiss Robotics PG-70 on the thesis's MELFA arm (seed 001 §3.4.3): optimal 60 mm,
# viable 10-72 mm. The finger figures are our choice (PG-70 standard jaws, roughly
# 30 mm long and 20 mm wide, 10 mm thick); the finger depth is also the height the
# palm sphere feature is raised by (seed 001 §3.4.4).
PG70_MIN_WIDTH = 0.010  # m
PG70_OPTIMAL_WIDTH = 0.060  # m
PG70_MAX_WIDTH = 0.072  # m
PG70_FINGER_DEPTH = 0.030  # m, fingertip to palm along the approach
PG70_FINGER_WIDTH = 0.020  # m, across the closing direction
PG70_FINGER_THICKNESS = 0.010  # m, along the closing direction
PG70_PALM_SIZE = (0.090, 0.110, 0.095)  # m, PG-70 housing (x, y, z) in the grasp frame
PG70_TIP_OFFSET = 0.0  # m, our choice: the grasp origin at the fingertips
PG70_PAD_LENGTH = 0.020  # m, our choice: the lower 20 mm of the jaw's inner face
SUCTION_RADIUS = 0.010  # m, a 20 mm cup

# Franka Panda hand: 0-80 mm stroke (datasheet); the boxes bound the collision meshes
# of pybullet_data's franka_panda/panda.urdf (meshes/collision/hand.obj, finger.obj),
# in the grasp frame, whose origin is the TCP 0.1034 m below the flange (sim/robot.py):
# hand mesh x ±31.6 mm, y -104..100 mm, z -25.9..66.0 mm below the flange; each finger
# mesh 21 mm (x) by 26.4 mm (y, its widest, at the root) by 53.8 mm, mounted 58.4 mm
# below the flange, so the fingertip is 112.2 mm below it (8.8 mm past the TCP) and
# 46.2 mm below the palm's underside. The flat inner pad is the lowest 17.8 mm.
# tests/sim/test_hand_geometry.py checks these against pybullet's link AABBs.
PANDA_MIN_WIDTH = 0.0  # m
PANDA_OPTIMAL_WIDTH = 0.040  # m, mid-stroke
PANDA_MAX_WIDTH = 0.080  # m
PANDA_FINGER_DEPTH = 0.0462  # m, fingertip to the palm's underside
PANDA_FINGER_WIDTH = 0.021  # m
PANDA_FINGER_THICKNESS = 0.0264  # m
PANDA_PALM_SIZE = (0.0632, 0.208, 0.0919)  # m (y made symmetric: ±104 mm)
PANDA_TIP_OFFSET = 0.0088  # m, fingertip past the TCP along the approach
PANDA_PAD_LENGTH = 0.0178  # m


class Prefilter(IntEnum):
    """Why a candidate is marked (seed 001 §3.6.1).

    ``OK``, ``TOO_NARROW``, ``COLLIDING`` and ``APPROACH_COLLISION`` candidates are
    kept (a person labels them, the ranker learns from them). ``OUTSIDE_WORKSPACE``,
    ``TOO_WIDE`` and ``TOO_LOW`` candidates are removed by the planner before its
    sample and so never appear in its output; the codes exist for explicitly
    requested keys (:func:`core.planners.edge_pairs.features_for_keys`) and for
    documentation. Any code but ``OK`` ranks below every ``OK`` candidate
    (:meth:`GraspSet.order`).
    """

    OK = 0
    TOO_NARROW = 1  # 3D width below the narrow threshold (15 mm)
    TOO_LOW = 2  # a contact less than 15 mm above the table
    COLLIDING = 3  # a sphere feature above the collision threshold
    OUTSIDE_WORKSPACE = 4  # midpoint out of the robot's reach (removed)
    TOO_WIDE = 5  # 3D width above 100 mm (removed)
    APPROACH_COLLISION = 6  # cloud points inside the hand's swept volume (core.sweep)
    NOT_GRASPABLE = 7  # the planner marks it and says why (seed 003: a standing object); kept, not executed


def rank_order(
    scores: npt.ArrayLike, prefilter: npt.ArrayLike, keys: npt.ArrayLike
) -> npt.NDArray[np.intp]:
    """(N,) indices: prefilter OK first, then descending score (NaN last), then key.

    Args:
        scores: (N,) float scores, higher is better.
        prefilter: (N,) int :class:`Prefilter` codes.
        keys: (N,) str candidate keys (the tie break).
    """
    scores = np.asarray(scores, dtype=np.float64)
    scores = np.where(np.isnan(scores), -np.inf, scores)
    marked = np.asarray(prefilter) != Prefilter.OK
    return np.lexsort((np.asarray(keys), -scores, marked)).astype(np.intp)


def _check_positive(value: float, name: str, allow_zero: bool = False) -> None:
    ok = value >= 0 if allow_zero else value > 0
    if not (np.isfinite(value) and ok):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"GripperSpec.{name}: expected a finite number {bound}, got {value!r}")


@dataclass(frozen=True)
class GripperSpec:
    """A gripper, as far as planning needs it. Lengths in metres.

    Attributes:
        kind: ``two_finger`` | ``suction`` | ``three_finger``.
        min_width: smallest viable opening at the contacts.
        optimal_width: preferred opening (the distance feature's zero).
        max_width: largest opening.
        finger_depth: fingertip to palm along the approach direction.
        finger_width: finger extent across the closing direction.
        finger_thickness: finger extent along the closing direction.
        palm_size: (x, y, z) extent of the palm box in the grasp frame.
        suction_radius: suction cup radius.
        tip_offset: how far the fingertips reach past the grasp origin along the
            approach (the origin is ``tip_offset`` above the tips).
        pad_length: length of the fingers' flat inner pads, from the tips up.
    """

    kind: str = "two_finger"
    min_width: float = PG70_MIN_WIDTH
    optimal_width: float = PG70_OPTIMAL_WIDTH
    max_width: float = PG70_MAX_WIDTH
    finger_depth: float = PG70_FINGER_DEPTH
    finger_width: float = PG70_FINGER_WIDTH
    finger_thickness: float = PG70_FINGER_THICKNESS
    palm_size: tuple[float, float, float] = PG70_PALM_SIZE
    suction_radius: float = SUCTION_RADIUS
    tip_offset: float = PG70_TIP_OFFSET
    pad_length: float = PG70_PAD_LENGTH

    def __post_init__(self) -> None:
        if self.kind not in GRIPPER_KINDS:
            raise ValueError(f"GripperSpec.kind: expected one of {GRIPPER_KINDS}, got {self.kind!r}")
        _check_positive(self.min_width, "min_width", allow_zero=True)
        for name in ("optimal_width", "max_width", "finger_depth", "finger_width",
                     "finger_thickness", "suction_radius", "pad_length"):
            _check_positive(getattr(self, name), name)
        _check_positive(self.tip_offset, "tip_offset", allow_zero=True)
        if self.pad_length > self.finger_depth:
            raise ValueError(
                f"GripperSpec.pad_length: {self.pad_length} is longer than the finger ({self.finger_depth})"
            )
        if self.min_width > self.max_width:
            raise ValueError(
                f"GripperSpec.min_width: {self.min_width} is above max_width {self.max_width}"
            )
        if not self.min_width <= self.optimal_width <= self.max_width:
            raise ValueError(
                f"GripperSpec.optimal_width: {self.optimal_width} is outside "
                f"[min_width, max_width] = [{self.min_width}, {self.max_width}]"
            )
        palm = tuple(float(v) for v in self.palm_size)
        if len(palm) != 3 or not all(np.isfinite(v) and v > 0 for v in palm):
            raise ValueError(f"GripperSpec.palm_size: expected three positive lengths, got {self.palm_size!r}")
        object.__setattr__(self, "palm_size", palm)

    @classmethod
    def pg70(cls) -> GripperSpec:
        """The thesis's Weiss PG-70 (the default)."""
        return cls()

    @classmethod
    def panda(cls) -> GripperSpec:
        """The Franka Panda hand: 0-80 mm."""
        return cls(
            kind="two_finger",
            min_width=PANDA_MIN_WIDTH,
            optimal_width=PANDA_OPTIMAL_WIDTH,
            max_width=PANDA_MAX_WIDTH,
            finger_depth=PANDA_FINGER_DEPTH,
            finger_width=PANDA_FINGER_WIDTH,
            finger_thickness=PANDA_FINGER_THICKNESS,
            palm_size=PANDA_PALM_SIZE,
            tip_offset=PANDA_TIP_OFFSET,
            pad_length=PANDA_PAD_LENGTH,
        )


# (field, trailing shape, dtype kind) checked on construction; None = any size.
_ARRAY_FIELDS: tuple[tuple[str, tuple[int | None, ...], np.dtype | None], ...] = (
    ("keys", (), None),
    ("T_world_grasp", (4, 4), np.dtype(np.float64)),
    ("width", (), np.dtype(np.float64)),
    ("contacts_world", (None, 3), np.dtype(np.float64)),
    ("contacts_px", (None, 2), None),
    ("features", (None,), np.dtype(np.float32)),
    ("quality", (), np.dtype(np.float64)),
    ("scores", (), np.dtype(np.float64)),
    ("prefilter", (), np.dtype(np.int8)),
)


@dataclass(frozen=True, eq=False)
class GraspSet:
    """N grasp candidates as a struct of arrays (world frame, metres).

    Attributes:
        planner: name of the planner that made them, e.g. ``edge_pairs``.
        kind: gripper kind, ``two_finger`` | ``suction`` | ``three_finger``.
        keys: (N,) unicode, stable candidate ids (e.g. ``edge:312,118:355,120``).
        T_world_grasp: (N, 4, 4) float64 grasp poses (FORMATS.md grasp frame).
        width: (N,) float64 finger opening at the contacts, m.
        contacts_world: (N, k, 3) float64 contact points, m (k = 2 for pairs).
        contacts_px: (N, k, 2) contact pixels in (u = column, v = row) order; int
            for edge pairs, float where a planner has sub-pixel contacts.
        features: (N, F) float32 feature matrix.
        feature_names: (F,) names of the feature columns.
        quality: (N,) float64, the planner's own quality metric.
        scores: (N,) float64, the ranker's output (higher is better).
        prefilter: (N,) int8 :class:`Prefilter` codes.
    """

    planner: str
    kind: str
    keys: npt.NDArray[np.str_]
    T_world_grasp: npt.NDArray[np.float64]
    width: npt.NDArray[np.float64]
    contacts_world: npt.NDArray[np.float64]
    contacts_px: npt.NDArray[np.generic]
    features: npt.NDArray[np.float32]
    feature_names: tuple[str, ...]
    quality: npt.NDArray[np.float64]
    scores: npt.NDArray[np.float64]
    prefilter: npt.NDArray[np.int8]

    def __post_init__(self) -> None:
        keys = np.asarray(self.keys)
        if keys.ndim != 1:
            raise ValueError(f"GraspSet.keys: expected shape (N,), got {keys.shape}")
        if keys.dtype.kind != "U":
            keys = keys.astype(str) if keys.size else np.zeros(0, dtype="<U1")
        n = keys.shape[0]
        object.__setattr__(self, "keys", keys)
        object.__setattr__(self, "feature_names", tuple(str(f) for f in self.feature_names))
        n_features = len(self.feature_names)
        for name, trailing, dtype in _ARRAY_FIELDS[1:]:
            value = np.asarray(getattr(self, name))
            if dtype is not None:
                value = value.astype(dtype, copy=False)
            expected = (n, *[n_features if (name == "features" and t is None) else t for t in trailing])
            ok = value.ndim == len(expected) and all(
                e is None or e == s for e, s in zip(expected, value.shape)
            )
            if not ok:
                shown = tuple("k" if e is None else e for e in expected)
                raise ValueError(f"GraspSet.{name}: expected shape {shown}, got {value.shape}")
            object.__setattr__(self, name, value)
        k = self.contacts_world.shape[1]
        if self.contacts_px.shape[1] != k:
            raise ValueError(
                f"GraspSet.contacts_px: expected {k} contacts like contacts_world, "
                f"got {self.contacts_px.shape[1]}"
            )
        if self.kind not in GRIPPER_KINDS:
            raise ValueError(f"GraspSet.kind: expected one of {GRIPPER_KINDS}, got {self.kind!r}")

    def __len__(self) -> int:
        return int(self.keys.shape[0])

    @classmethod
    def empty(
        cls, planner: str, kind: str = "two_finger", feature_names: Sequence[str] = (), n_contacts: int = 2
    ) -> GraspSet:
        """An empty set with the given feature columns."""
        return cls(
            planner=planner,
            kind=kind,
            keys=np.zeros(0, dtype="<U1"),
            T_world_grasp=np.zeros((0, 4, 4)),
            width=np.zeros(0),
            contacts_world=np.zeros((0, n_contacts, 3)),
            contacts_px=np.zeros((0, n_contacts, 2), dtype=np.int32),
            features=np.zeros((0, len(feature_names)), dtype=np.float32),
            feature_names=tuple(feature_names),
            quality=np.zeros(0),
            scores=np.zeros(0),
            prefilter=np.zeros(0, dtype=np.int8),
        )

    def _arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name, _, _ in _ARRAY_FIELDS}

    def subset(self, mask_or_indices: npt.ArrayLike) -> GraspSet:
        """A new set with the candidates selected by a (N,) bool mask or an index array."""
        selector = np.asarray(mask_or_indices)
        if selector.dtype == bool:
            if selector.shape != (len(self),):
                raise ValueError(f"GraspSet.subset: expected a ({len(self)},) mask, got {selector.shape}")
        else:
            selector = selector.astype(np.intp).reshape(-1)
        return GraspSet(
            planner=self.planner,
            kind=self.kind,
            feature_names=self.feature_names,
            **{name: value[selector] for name, value in self._arrays().items()},
        )

    def with_scores(self, scores: npt.ArrayLike) -> GraspSet:
        """A copy with new (N,) ranker scores."""
        arrays = self._arrays()
        arrays["scores"] = np.asarray(scores, dtype=np.float64)
        return GraspSet(planner=self.planner, kind=self.kind, feature_names=self.feature_names, **arrays)

    @classmethod
    def concat(cls, sets: Sequence[GraspSet]) -> GraspSet:
        """Concatenate sets of the same planner, kind and feature columns."""
        if not sets:
            raise ValueError("GraspSet.concat: expected at least one GraspSet")
        first = sets[0]
        for other in sets[1:]:
            for name in ("planner", "kind", "feature_names"):
                if getattr(other, name) != getattr(first, name):
                    raise ValueError(
                        f"GraspSet.{name}: cannot concat {getattr(other, name)!r} with "
                        f"{getattr(first, name)!r}"
                    )
        arrays = {
            name: np.concatenate([s._arrays()[name] for s in sets], axis=0)
            for name, _, _ in _ARRAY_FIELDS
        }
        return cls(planner=first.planner, kind=first.kind, feature_names=first.feature_names, **arrays)

    def order(self) -> npt.NDArray[np.intp]:
        """(N,) rank order: unmarked (prefilter OK) candidates first, then by descending
        score (NaN last), ties broken by key.

        A marked candidate (any prefilter code) never ranks above an unmarked one
        (issue 11, seed 001 §3.6.1); it is still in the set, to show and label.
        """
        return rank_order(self.scores, self.prefilter, self.keys)

    def index_of(self, key: str) -> int:
        """Index of the candidate with this key; ValueError naming the key if absent."""
        hits = np.flatnonzero(self.keys == key)
        if hits.size == 0:
            raise ValueError(f"GraspSet.keys: no candidate with key {key!r}")
        return int(hits[0])

    def save_npz(self, path: str | os.PathLike[str]) -> Path:
        """Write the set losslessly to an ``.npz`` file (no pickles); returns the path."""
        path = Path(path)
        np.savez_compressed(
            path,
            planner=np.array(self.planner),
            kind=np.array(self.kind),
            feature_names=np.array(self.feature_names, dtype=str).reshape(-1),
            **self._arrays(),
        )
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load_npz(cls, path: str | os.PathLike[str]) -> GraspSet:
        """Read a set written by :meth:`save_npz`; ValueError naming the file and field if broken."""
        path = Path(path)
        with np.load(path, allow_pickle=False) as data:
            missing = [f.name for f in fields(cls) if f.name not in data.files]
            if missing:
                raise ValueError(f"{path}: {missing[0]}: missing from the grasp file")
            arrays = {name: data[name] for name, _, _ in _ARRAY_FIELDS}
            try:
                return cls(
                    planner=str(data["planner"]),
                    kind=str(data["kind"]),
                    feature_names=tuple(str(f) for f in data["feature_names"]),
                    **arrays,
                )
            except ValueError as exc:
                raise ValueError(f"{path}: {exc}") from exc
