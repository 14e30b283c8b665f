"""Grasp adjustment (seed 004 §3–5): a box model of the gripper, a 7-term cost, local/global search.

- ``config``: ``AdjustConfig`` (the seed's weights and search figures), the term names;
- ``gripper_model``: the palm, finger, space and target boxes cut from a ``GripperSpec``;
- ``cloud``: the view an adjustment runs on (table dropped, voxel-thinned, normals, KD-tree);
- ``cost``: the seven terms of P poses at once;
- ``search``: start poses and the coordinate-wise descent, ``adjust_grasp``;
- ``reference``: a naive per-point loop of the cost (the tests' oracle, the benchmark's baseline);
- ``stage``: ``AdjustStage``, registered as ``adjust_local`` / ``adjust_global``; the terms as
  named columns (``TERM_FEATURES``, ``with_term_features``) for colouring and tables.
"""

from __future__ import annotations

from core.planners.adjust.cloud import EmptyCloudError, PreparedCloud, prepare_cloud
from core.planners.adjust.config import (
    COST_TERM_MEANINGS,
    COST_TERMS,
    SEARCH_MODES,
    SEED_WEIGHTS,
    AdjustConfig,
    BoxModelConfig,
)
from core.planners.adjust.cost import PoseCosts, evaluate_poses
from core.planners.adjust.gripper_model import BOX_NAMES, GripperBoxModel, box_model
from core.planners.adjust.search import AdjustmentResult, adjust_grasp, adjust_on_cloud, start_poses
from core.planners.adjust.stage import (
    TERM_FEATURES,
    TERM_UNITS,
    AdjustStage,
    adjust_global,
    adjust_local,
    term_columns,
    with_term_features,
)

__all__ = [
    "BOX_NAMES",
    "COST_TERMS",
    "COST_TERM_MEANINGS",
    "SEARCH_MODES",
    "SEED_WEIGHTS",
    "TERM_FEATURES",
    "TERM_UNITS",
    "AdjustConfig",
    "AdjustStage",
    "AdjustmentResult",
    "BoxModelConfig",
    "EmptyCloudError",
    "GripperBoxModel",
    "PoseCosts",
    "PreparedCloud",
    "adjust_global",
    "adjust_grasp",
    "adjust_local",
    "adjust_on_cloud",
    "box_model",
    "evaluate_poses",
    "prepare_cloud",
    "start_poses",
    "term_columns",
    "with_term_features",
]
