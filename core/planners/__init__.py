"""Grasp planners: one module per planner, all returning the same ``GraspSet`` record.

Every planner joins one interface (``core.planners.base``: ``Planner``, ``GraspStage``
and the registry). Callers use ``get_planner(name)``; a planner module registers itself
here with one line.

- ``edge_pairs``: seed 001's edge-point contact pairs with 42 features (two fingers).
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
