"""One GPA candidate while planning, and the ``GraspSet`` built from many."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.grasps import GraspSet, Prefilter
from core.planners.gpa.metrics import COLUMN, METRIC_NAMES, MODE_KINDS, MODES, empty_row
from core.scene import Scene, world_to_pixels

N_CONTACTS = 3  # every GPA set has 3 contact slots: suction uses 1, two fingers 2 (rest NaN)


@dataclass
class Candidate:
    """A grasp being planned.

    Attributes:
        key: stable id (``<prefix>:<object>:<geometry in mm>``).
        mode: one of ``metrics.MODES``.
        T_world_grasp: (4, 4) FORMATS.md grasp frame of the mode.
        width: the finger opening, m (two fingers: the walls' distance plus a margin a side;
            suction: the cup diameter; three fingers: the contact circle's diameter).
        contacts: (k, 3) contact points, m (k = 1, 2 or 3).
        quality: the mode's quality in [0, 1].
        metrics: metric values by name (``metrics.METRIC_NAMES``).
        prefilter: a ``Prefilter`` code (OK, TOO_LOW or COLLIDING).
        note: why it is marked (the collision check's count), for its ``CandidateReason``.
    """

    key: str
    mode: str
    T_world_grasp: npt.NDArray[np.float64]
    width: float
    contacts: npt.NDArray[np.float64]
    quality: float
    metrics: dict[str, float] = field(default_factory=dict)
    prefilter: int = int(Prefilter.OK)
    note: str = ""


def mm(values: npt.ArrayLike) -> str:
    """Comma-joined whole millimetres of lengths in metres (the geometry part of a key)."""
    return ",".join(str(int(v)) for v in np.rint(np.asarray(values, dtype=np.float64).reshape(-1) * 1000.0))


def frame_from_z(z_axis: npt.ArrayLike, origin: npt.ArrayLike, x_hint: npt.ArrayLike = (1.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) a frame with the given z axis at ``origin``; x is ``x_hint`` made orthogonal."""
    z = np.asarray(z_axis, dtype=np.float64)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_hint, dtype=np.float64) - np.dot(x_hint, z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x = x / np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, origin
    return T


def to_grasp_set(planner: str, scene: Scene, candidates: list[Candidate], kind: str | None = None) -> GraspSet:
    """A ``GraspSet`` of the candidates (features = the metric columns, scores = quality).

    ``kind`` is the set's gripper kind; by default the kind of the first candidate's
    mode (a ``gpa`` set may mix modes: ``candidate_kinds`` gives each row's kind).
    """
    if kind is None:
        kind = MODE_KINDS[candidates[0].mode] if candidates else "two_finger"
    if not candidates:
        return GraspSet(**_empty_fields(planner, kind))
    n = len(candidates)
    contacts = np.full((n, N_CONTACTS, 3), np.nan)
    features = np.empty((n, len(METRIC_NAMES)), dtype=np.float32)
    for i, c in enumerate(candidates):
        contacts[i, : len(c.contacts)] = c.contacts
        row = empty_row()
        for name, value in c.metrics.items():
            row[COLUMN[name]] = value
        row[COLUMN["mode"]] = MODES.index(c.mode)
        row[COLUMN["gpa_quality"]] = c.quality
        features[i] = row
    flat = contacts.reshape(-1, 3)
    px = np.full((len(flat), 2), np.nan)
    finite = np.all(np.isfinite(flat), axis=1)
    if finite.any():
        px[finite] = world_to_pixels(flat[finite], scene.K, scene.T_world_cam)[0]
    quality = np.array([c.quality for c in candidates], dtype=np.float64)
    return GraspSet(
        planner=planner,
        kind=kind,
        keys=np.array([c.key for c in candidates]),
        T_world_grasp=np.stack([c.T_world_grasp for c in candidates]),
        width=np.array([c.width for c in candidates], dtype=np.float64),
        contacts_world=contacts,
        contacts_px=px.reshape(n, N_CONTACTS, 2),
        features=features,
        feature_names=METRIC_NAMES,
        quality=quality,
        scores=quality.copy(),
        prefilter=np.array([c.prefilter for c in candidates], dtype=np.int8),
    )


def _empty_fields(planner: str, kind: str) -> dict:
    return dict(
        planner=planner, kind=kind, keys=np.zeros(0, dtype="<U1"), T_world_grasp=np.zeros((0, 4, 4)),
        width=np.zeros(0), contacts_world=np.zeros((0, N_CONTACTS, 3)),
        contacts_px=np.zeros((0, N_CONTACTS, 2)), features=np.zeros((0, len(METRIC_NAMES)), np.float32),
        feature_names=METRIC_NAMES, quality=np.zeros(0), scores=np.zeros(0), prefilter=np.zeros(0, np.int8),
    )


def candidate_kinds(grasps: GraspSet) -> npt.NDArray[np.str_]:
    """(N,) gripper kind of each candidate: from the ``mode`` column for GPA sets, else ``grasps.kind``."""
    if tuple(grasps.feature_names) == METRIC_NAMES and len(grasps):
        codes = grasps.features[:, grasps.feature_names.index("mode")]
        return np.array([MODE_KINDS[MODES[int(c)]] for c in codes])
    return np.full(len(grasps), grasps.kind)


def candidate_modes(grasps: GraspSet) -> npt.NDArray[np.str_]:
    """(N,) GPA mode of each candidate (``metrics.MODES``); ValueError for a non-GPA set."""
    if "mode" not in grasps.feature_names:
        raise ValueError(f"GraspSet.feature_names: planner {grasps.planner!r} has no 'mode' column")
    codes = grasps.features[:, grasps.feature_names.index("mode")]
    return np.array([MODES[int(c)] for c in codes], dtype="<U12")
