"""The 42 pair features of seed 001 §3.4, vectorised, with their registry.

Groups (one module each): ``angle`` (24), ``discontinuity`` (6), ``distance`` (7),
``sphere`` (3), ``height`` (2). ``context`` holds the per-scene and per-contact
precomputation, ``registry`` the names and indicator bands and the feature sets
(``FEATURE_SETS``: ``thesis``, the 42, and ``thesis+clearance``, the 42 and the
extension of ``clearance``; ``feature_columns`` selects a set's columns by name), ``reference`` a naive
one-pair-at-a-time oracle, ``heuristic`` the hand-made score used before a ranker is
trained.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.features.angle import angle_features, line_angle
from core.features.config import FeatureConfig
from core.features.context import ContactTable, FeatureContext, contact_table, prepare_context
from core.features.discontinuity import discontinuity_features
from core.features.distance import distance_features
from core.features.height import height_features
from core.features.heuristic import heuristic_score
from core.features.registry import (
    CLEARANCE_NAMES,
    DEFAULT_FEATURE_SET,
    FEATURE_NAMES,
    FEATURE_SETS,
    N_FEATURES,
    THESIS,
    THESIS_CLEARANCE,
    FeatureInfo,
    feature_columns,
    feature_index,
    feature_registry,
    feature_set_names,
    feature_set_of,
)
from core.features.sphere import sphere_features
from core.grasps import GripperSpec

__all__ = [
    "CLEARANCE_NAMES",
    "DEFAULT_FEATURE_SET",
    "FEATURE_NAMES",
    "FEATURE_SETS",
    "N_FEATURES",
    "THESIS",
    "THESIS_CLEARANCE",
    "ContactTable",
    "FeatureConfig",
    "FeatureContext",
    "FeatureInfo",
    "contact_table",
    "feature_columns",
    "feature_index",
    "feature_registry",
    "feature_set_names",
    "feature_set_of",
    "heuristic_score",
    "pair_features",
    "prepare_context",
]


def pair_features(
    context: FeatureContext,
    contacts: ContactTable,
    i: npt.NDArray[np.integer],
    j: npt.NDArray[np.integer],
    gripper: GripperSpec | None = None,
) -> npt.NDArray[np.float64]:
    """All 42 features of N pairs of contacts.

    Args:
        context: the prepared scene.
        contacts: per-contact data (pixels, world points, histogram peaks).
        i, j: (N,) indices of contact 1 and contact 2 into ``contacts``; contact 1
            should be the canonically smaller pixel.
        gripper: optimal width and finger depth (PG-70 by default).

    Returns:
        (N, 42) float64, columns in ``FEATURE_NAMES`` order.
    """
    gripper = gripper or GripperSpec()
    config = context.config
    i = np.asarray(i, dtype=np.intp)
    j = np.asarray(j, dtype=np.intp)
    px1, px2 = contacts.px[i], contacts.px[j]
    xyz1, xyz2 = contacts.xyz[i], contacts.xyz[j]
    return np.concatenate(
        [
            angle_features(contacts.peaks, i, j, line_angle(px1, px2), config),
            discontinuity_features(context.depth_filled, context.intensity, px1, px2, config),
            distance_features(
                px1, px2, xyz1, xyz2, gripper.optimal_width, context.robot_origin, context.camera_origin
            ),
            sphere_features(
                context.tree, xyz1, xyz2, config.sphere_offset, config.sphere_radius,
                gripper.finger_depth, config.kdtree_workers,
            ),
            height_features(xyz1, xyz2, context.table_z),
        ],
        axis=1,
    )
