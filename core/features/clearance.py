"""Clearance features (issue 11): an extension set beside the 42 thesis features, from the hand fit.

The thesis's 42 columns (``FEATURE_NAMES``) are unchanged; a ``GraspSet`` of the
edge-pair planner carries them followed by these, and a ranker is trained on a
*feature set*: ``thesis`` (the 42) or ``thesis+clearance`` (the 42 and these).

==========================  =====  ===========================================================
name                        unit   meaning
==========================  =====  ===========================================================
clearance_finger_c1         mm     free gap outside the finger at contact 1 along the approach
clearance_finger_c2         mm     the same at contact 2
clearance_palm              mm     gap between the palm's underside and the highest point below it
sweep_points                count  cloud points inside the swept hand (0 = a free approach)
sweep_points_enlarged       count  cloud points inside the swept hand grown by ``enlarge`` a side
opening                     mm     the chosen finger opening (``GraspSet.width``)
grasp_depth                 mm     how far the grasp origin goes past the contacts' midpoint
==========================  =====  ===========================================================
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.features.registry import (
    CLEARANCE_NAMES,
    FEATURE_NAMES,
    FEATURE_SETS,
    THESIS,
    THESIS_CLEARANCE,
    FeatureInfo,
    feature_set_names,
    feature_set_of,
)
from core.hand_fit import HandFit
from core.sweep import SweepConfig

__all__ = [
    "ALL_FEATURE_NAMES",
    "CLEARANCE_NAMES",
    "FEATURE_SETS",
    "THESIS",
    "THESIS_CLEARANCE",
    "clearance_features",
    "clearance_registry",
    "feature_set_names",
    "feature_set_of",
]

ALL_FEATURE_NAMES: tuple[str, ...] = FEATURE_SETS[THESIS_CLEARANCE]  # what the edge-pair planner writes
MM = 1000.0  # mm per m
# Our choices for the bands: green with a finger's worth of room, yellow with any.
GREEN_CLEARANCE = 5.0  # mm


def clearance_features(fit: HandFit) -> npt.NDArray[np.float64]:
    """(N, 7) float64 clearance columns in ``CLEARANCE_NAMES`` order (mm, counts)."""
    return np.column_stack(
        [
            MM * fit.finger_margin[:, 0],
            MM * fit.finger_margin[:, 1],
            MM * fit.palm_margin,
            fit.swept_points.astype(np.float64),
            fit.enlarged_points.astype(np.float64),
            MM * fit.opening,
            MM * fit.depth,
        ]
    )


def clearance_registry(config: SweepConfig | None = None, start: int = len(FEATURE_NAMES)) -> tuple[FeatureInfo, ...]:
    """The :class:`FeatureInfo` of the clearance columns, indexed from ``start``."""
    config = config or SweepConfig()
    hand = config.hand
    cap = MM * config.margin_cap
    grow = MM * config.enlarge
    choice = (
        f"hand boxes of GripperSpec {hand.max_width * MM:g} mm hand swept {config.pregrasp_distance * MM:g} mm "
        f"from the pre-grasp; margins capped at {cap:g} mm"
    )
    room = ((GREEN_CLEARANCE, cap),)
    free = ((0.0, cap),)
    opening = ((config.opening_margin * 2 * MM, hand.max_width * MM),)
    rows = [
        ("clearance", "mm", "free gap outside the finger at c1 along the approach (negative: points inside)", True,
         room, free, choice),
        ("clearance", "mm", "free gap outside the finger at c2 along the approach (negative: points inside)", True,
         room, free, choice),
        ("clearance", "mm", "gap between the palm's underside and the highest point below it", True,
         room, free, choice),
        ("clearance", "count", "cloud points inside the hand's swept volume (0 = a free approach)", True,
         ((0.0, 0.0),), ((0.0, 0.0),), choice),
        ("clearance", "count", f"cloud points inside the swept volume grown by {grow:g} mm a side", True,
         ((0.0, 0.0),), ((0.0, 10.0),), choice),
        ("clearance", "mm", "the chosen finger opening (the plan's width)", True, opening, opening, choice),
        ("clearance", "mm", "grasp origin past the contacts' midpoint along the approach", False, (), (), choice),
    ]
    return tuple(
        FeatureInfo(start + offset, name, group, unit, meaning, interpretable, green, yellow, text)
        for offset, (name, (group, unit, meaning, interpretable, green, yellow, text)) in enumerate(
            zip(CLEARANCE_NAMES, rows, strict=True)
        )
    )
