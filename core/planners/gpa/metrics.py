"""The GPA planners' named quality metrics: the feature columns of their ``GraspSet``.

Every GPA planner (``gpa``, ``suction``, ``three_finger``, ``cluster``, ``bbox``)
writes the same columns, so their sets concatenate and the browser can colour by any
of them; a column that does not apply to a candidate's mode is NaN. Each column is a
``core.features.registry.FeatureInfo`` (unit, meaning, red/yellow/green bands) like
the 42 edge-pair features.
"""

from __future__ import annotations

import numpy as np

from core.features.registry import FeatureInfo

# Mode codes of the ``mode`` column, and the gripper kind of each.
MODES = ("suction", "three_finger", "cluster", "bbox")
MODE_KINDS = {"suction": "suction", "three_finger": "three_finger", "cluster": "two_finger", "bbox": "two_finger"}

# (name, unit, meaning, green, yellow) in column order. Bands are ours.
_ROWS: tuple[tuple[str, str, str, tuple, tuple], ...] = (
    ("object_id", "count", "segment id of the object the grasp is on", (), ()),
    ("pick_rank", "count", "the object's place in the picking order, 0 = picked first (seed 000 §3.1)",
     ((0.0, 0.0),), ((0.0, 2.0),)),
    ("order_g", "-", "g = (h + 1) c e v of the object (seed 000 eq. 1)", (), ()),
    ("sphericity", "-", "rho, share of occupied normal histogram intervals in [0, 1] (seed 000 §3.2)", (), ()),
    ("roundness", "-", "phi = 4 pi A / P^2 of the object's projected convex hull (seed 000 eq. 3)", (), ()),
    ("irregularity", "-", "share of the object's points not on large flat faces (seed 000 §3)", (), ()),
    ("mode", "code", "0 suction, 1 three fingers, 2 Cluster, 3 BBox", (), ()),
    ("d_cog", "m", "distance from the grasp point to the object's centroid (seed 000 §3.3)",
     ((0.0, 0.005),), ((0.0, 0.015),)),
    ("grip_depth", "m", "depth of the grip below the object's highest point (seed 000 §3.4)",
     ((0.015, 1.0),), ((0.005, 1.0),)),
    ("approach_tilt", "deg", "angle between the approach and straight down", ((0.0, 15.0),), ((0.0, 45.0),)),
    ("surface_spread", "m", "spread of the mean heights of 5 sectors under the cup (irregularity)",
     ((0.0, 0.0008),), ((0.0, 0.0015),)),
    ("cup_coverage", "-", "share of the cup disc on the face mask", ((0.99, 1.0),), ((0.97, 1.0),)),
    ("wall_angle", "deg", "deviation of the two walls from anti-parallel (seed 000 §3.5)",
     ((0.0, 5.0),), ((0.0, 15.0),)),
    ("gpa_quality", "-", "the planner's quality in [0, 1] (the mode's metric, normalised)",
     ((0.6, 1.0),), ((0.25, 1.0),)),
)
METRIC_NAMES: tuple[str, ...] = tuple(row[0] for row in _ROWS)
COLUMN = {name: i for i, name in enumerate(METRIC_NAMES)}


def metric_registry() -> tuple[FeatureInfo, ...]:
    """The GPA metric columns with units, meanings and bands, in column order."""
    return tuple(
        FeatureInfo(index=i, name=name, group="gpa", unit=unit, meaning=meaning, interpretable=True,
                    green=green, yellow=yellow)
        for i, (name, unit, meaning, green, yellow) in enumerate(_ROWS)
    )


def empty_row() -> np.ndarray:
    """(F,) float32 metric row, all NaN."""
    return np.full(len(METRIC_NAMES), np.nan, dtype=np.float32)
