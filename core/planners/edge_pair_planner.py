"""The edge-pair planner (seed 001) behind the one planner interface of ``core.planners.base``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from core.grasps import GraspSet
from core.planners.base import Progress
from core.scene import Scene


class EdgePairPlanner:
    """Seed 001's edge-point contact pairs with the 42 features (two fingers), each fitted to the
    Panda hand (``core.hand_fit``: depth, opening = ``width``, swept-volume check) with the
    clearance extension features after the 42.

    Args:
        config: a ``core.planners.edge_pairs.PlannerConfig``; None = the seed's figures.
    """

    name = "edge_pairs"
    key_prefix = "edge"
    kind = "two_finger"

    def __init__(self, config: Any = None):
        from core.planners.edge_pairs import PlannerConfig

        self.config = config if config is not None else PlannerConfig()

    def plan(self, scene: Scene, seed: int = 0, progress: Progress | None = None) -> GraspSet:
        """Candidates of ``scene`` (see ``core.planners.edge_pairs.plan``)."""
        from core.planners.edge_pairs import plan

        return plan(scene, self.config, seed=seed, progress=progress)

    def features_for_keys(self, scene: Scene, keys: Sequence[str]) -> GraspSet:
        """The candidates with exactly these keys (see ``edge_pairs.features_for_keys``)."""
        from core.planners.edge_pairs import features_for_keys

        return features_for_keys(scene, keys, self.config)
