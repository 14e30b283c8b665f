"""Grasp planners: one module per planner, all returning the same ``GraspSet`` record.

Every planner joins one interface (``core.planners.base``: ``Planner``, ``GraspStage``
and the registry). Callers use ``get_planner(name)``; a planner module registers itself
here with one line.

- ``edge_pairs``: seed 001's edge-point contact pairs with 42 features (two fingers).
- ``centre_point``: seed 003's grasp at each segment's centre, posed by a three-point plane normal.

Stages: ``adjust_local`` / ``adjust_global``, seed 004's grasp adjustment (``core.planners.adjust``).
"""

from __future__ import annotations

from core.planners.base import (
    GraspStage,
    Planner,
    RegistryEntry,
    get_planner,
    get_stage,
    key_planner,
    planner_entries,
    planner_for_key,
    register_planner,
    register_stage,
    stage_entries,
)
from core.planners.edge_pair_planner import EdgePairPlanner

__all__ = [
    "DEFAULT_PLANNER",
    "EdgePairPlanner",
    "GraspStage",
    "Planner",
    "RegistryEntry",
    "get_planner",
    "get_stage",
    "key_planner",
    "planner_entries",
    "planner_for_key",
    "register_planner",
    "register_stage",
    "stage_entries",
]

DEFAULT_PLANNER = "edge_pairs"

register_planner(
    EdgePairPlanner.name,
    EdgePairPlanner,
    "edge-point contact pairs, 42 features (seed 001)",
    EdgePairPlanner.kind,
    key_prefix=EdgePairPlanner.key_prefix,
)

# Grasp adjustment (seed 004), a stage after any planner: `get_stage("adjust_local" | "adjust_global")`.
from core.planners.adjust.stage import adjust_global, adjust_local  # noqa: E402

register_stage("adjust_local", adjust_local, "seed 004 adjustment, local: the pose and two 45° offsets")
register_stage("adjust_global", adjust_global, "seed 004 adjustment, global: a 5 x 5 grid of 3 cm, ±45°")

from core.planners.gpa.planners import GPA_PLANNERS  # noqa: E402  (after the base registry)

for _gpa in GPA_PLANNERS:
    register_planner(_gpa.name, _gpa, _gpa.summary, _gpa.kind, key_prefix=_gpa.key_prefix)

# Centre-point grasps (seed 003).
from core.planners.centre_point import CentrePointPlanner  # noqa: E402

register_planner(
    CentrePointPlanner.name,
    CentrePointPlanner,
    "one grasp at each segment's centre, posed by a three-point plane normal (seed 003)",
    CentrePointPlanner.kind,
    key_prefix=CentrePointPlanner.key_prefix,
)


# CNN grasp rectangles (seed 002); the factory imports the planner (and, on plan, torch) lazily.
def _cnn_planner(**options):
    from core.cnn.planner import CnnPlanner

    return CnnPlanner(**options)


register_planner("cnn", _cnn_planner, "CNN grasp rectangles on the RG-D image (seed 002)", "two_finger", key_prefix="cnn")
