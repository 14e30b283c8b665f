"""Typed records that services return and panels render (no viser, no free dicts).

``Explanation`` wraps the dict of ``core.planners.edge_pairs.explain`` once, at the
services boundary; everything above it reads attributes, never string keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class FeatureRow:
    """One feature of one candidate, with its registry entry."""

    name: str
    group: str
    unit: str
    meaning: str
    value: float
    rating: str | None  # "red" | "yellow" | "green" | None (not interpretable)
    green: tuple[tuple[float, float], ...] = ()  # inclusive intervals of the green band
    yellow: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Peaks:
    """The two dominant gradient orientations of each contact's patch."""

    bins: npt.NDArray[np.int64]  # (2, 2) histogram bins, -1 = none
    angles_deg: npt.NDArray[np.float64]  # (2, 2) degrees, NaN = none


@dataclass(frozen=True)
class Profile:
    """An image sampled along the contact line."""

    u: npt.NDArray[np.int64]  # (S,) px
    v: npt.NDArray[np.int64]  # (S,) px
    values: npt.NDArray[np.float64]  # (S,) image values
    threshold: float  # a jump is |values[s+1] - values[s]| above this
    jump_indices: npt.NDArray[np.intp]  # (J,) s of each jump


@dataclass(frozen=True)
class Spheres:
    """The three feature spheres (seed 001 §3.4) of a candidate."""

    names: tuple[str, ...]
    centres: npt.NDArray[np.float64]  # (3, 3) m, world frame
    radius: float  # m
    counts: npt.NDArray[np.float64]  # (3,) points inside each


@dataclass(frozen=True)
class Explanation:
    """Everything the inspector shows for one candidate."""

    key: str
    contacts_px: npt.NDArray[np.int64]  # (2, 2) (u, v)
    contacts_world: npt.NDArray[np.float64]  # (2, 3) m
    width: float  # m
    score: float
    prefilter: str  # Prefilter code name
    line_angle_deg: float  # image frame
    patches: Mapping[str, npt.NDArray[np.float64]]  # image -> (2, P, P)
    histograms: Mapping[str, Mapping[str, npt.NDArray[np.float64]]]  # image -> operator -> (2, bins)
    peaks: Mapping[str, Mapping[str, Peaks]]  # image -> operator -> peaks
    profiles: Mapping[str, Profile]  # image -> profile
    spheres: Spheres
    features: tuple[FeatureRow, ...]
    table_z: float = 0.0  # m
    rgb: npt.NDArray[np.uint8] | None = None  # (H, W, 3), for the pair image

    @classmethod
    def from_core(
        cls, data: Mapping[str, Any], table_z: float = 0.0, rgb: npt.NDArray[np.uint8] | None = None
    ) -> Explanation:
        """Wrap the dict of ``core.planners.edge_pairs.explain`` (the one place its keys are read)."""
        spheres = data["spheres"]
        return cls(
            key=str(data["key"]),
            contacts_px=np.asarray(data["contacts_px"], dtype=np.int64),
            contacts_world=np.asarray(data["contacts_world"], dtype=np.float64),
            width=float(data["width"]),
            score=float(data["score"]),
            prefilter=str(data["prefilter"]),
            line_angle_deg=float(data["line_angle_deg"]),
            patches={k: np.asarray(v, dtype=np.float64) for k, v in data["patches"].items()},
            histograms={
                image: {op: np.asarray(w, dtype=np.float64) for op, w in ops.items()}
                for image, ops in data["histograms"].items()
            },
            peaks={
                image: {
                    op: Peaks(np.asarray(p["bins"], dtype=np.int64), np.asarray(p["angles_deg"], dtype=np.float64))
                    for op, p in ops.items()
                }
                for image, ops in data["peaks"].items()
            },
            profiles={
                image: Profile(
                    np.asarray(p["u"], dtype=np.int64), np.asarray(p["v"], dtype=np.int64),
                    np.asarray(p["values"], dtype=np.float64), float(p["threshold"]),
                    np.asarray(p["jump_indices"], dtype=np.intp),
                )
                for image, p in data["profiles"].items()
            },
            spheres=Spheres(
                tuple(str(n) for n in spheres["names"]), np.asarray(spheres["centres"], dtype=np.float64),
                float(spheres["radius"]), np.asarray(spheres["counts"], dtype=np.float64),
            ),
            features=tuple(
                FeatureRow(
                    str(f["name"]), str(f["group"]), str(f["unit"]), str(f["meaning"]), float(f["value"]),
                    f.get("rating") or None,
                    tuple((float(a), float(b)) for a, b in f.get("green", ())),
                    tuple((float(a), float(b)) for a, b in f.get("yellow", ())),
                )
                for f in data["features"]
            ),
            table_z=float(table_z),
            rgb=rgb,
        )

    def spheres_drawn(self) -> list[tuple[npt.NDArray[np.float64], float]]:
        """(centre (3,) m, radius m) of each feature sphere, for drawing."""
        return [(centre, self.spheres.radius) for centre in self.spheres.centres]


@dataclass(frozen=True)
class TrainRow:
    """One ranker's line of the training table."""

    ranker: str
    ndcg_mean: float
    ndcg_std: float
    top1_precision: float
    fit_seconds: float


TRAIN_SAVE_BEST = "best held-out"  # the Train button's default pick (core.ranking.selection.select_ranker's)
TRAIN_SAVE_OPTIONS = (TRAIN_SAVE_BEST, "ndcg", "pairwise", "pointwise", "heuristic")  # then selection.ALL_RANKERS


@dataclass(frozen=True)
class TrainReport:
    """What training on the store gives: the table, the saved model and its name.

    The browser's view of ``core.ranking.selection.TrainReport`` (the routine `grasplab
    train` prints): the same rows, note and choice, plus the name the model is offered under.
    """

    rows: tuple[TrainRow, ...]
    cross_validated: bool
    selected: str  # the ranker saved
    model_name: str  # the name it is offered under
    n_scenes: int
    n_candidates: int
    note: str = ""  # one line: held-out figures, or training fit only and why
    best: str | None = None  # the best held-out row (None without cross-validation)
    picked: bool = False  # the user chose ``selected`` (else the default rule did)

