"""The five GPA planners behind the one planner interface (``core.planners.base``).

``gpa`` runs the decision flow; ``suction``, ``three_finger``, ``cluster`` and ``bbox``
run one mode on every object. Each offers ``plan_with_report`` (the per-object
reports: order, rho, phi, irregularity, mode and why) and ``metrics()`` (its named
metric columns, with units and bands).
"""

from __future__ import annotations

from collections.abc import Sequence

from core.features.registry import FeatureInfo
from core.grasps import GraspSet
from core.planners.base import Progress
from core.planners.gpa.config import GPAConfig
from core.planners.gpa.decision import GPAResult, plan_gpa, select_keys
from core.planners.gpa.metrics import metric_registry
from core.scene import Scene


class _GPABase:
    name = ""
    key_prefix = ""
    kind = ""
    mode: str | None = None
    summary = ""

    def __init__(self, config: GPAConfig | None = None):
        self.config = config if config is not None else GPAConfig()

    def plan_with_report(self, scene: Scene, seed: int = 0, progress: Progress | None = None) -> GPAResult:
        """Candidates and the per-object reports."""
        return plan_gpa(scene, self.config, self.mode, seed=seed, progress=progress)

    def plan(self, scene: Scene, seed: int = 0, progress: Progress | None = None) -> GraspSet:
        """Candidates of ``scene``; ``quality`` in [0, 1], ``scores`` rank the first-picked object first."""
        return self.plan_with_report(scene, seed, progress).grasps

    def features_for_keys(self, scene: Scene, keys: Sequence[str]) -> GraspSet:
        """Exactly the candidates with these keys (the scene re-planned without the per-object cap)."""
        return select_keys(plan_gpa(scene, self.config, self.mode, limit=None), keys)

    def metrics(self) -> tuple[FeatureInfo, ...]:
        """The metric columns of this planner's sets."""
        return metric_registry()


class GPAPlanner(_GPABase):
    """Seed 000's decision flow: FTF for round objects, else SC; then Cluster or BBox."""

    name = "gpa"
    key_prefix = "gpa"
    kind = "suction"  # its first choice for most objects; each row's kind: candidate_kinds()
    summary = "GPA decision flow: suction / three fingers / Cluster / BBox per object (seed 000)"


class SuctionPlanner(_GPABase):
    """SC on every object (seed 000 §3.3)."""

    name = "suction"
    key_prefix = "sc"
    kind = "suction"
    mode = "suction"
    summary = "GPA suction cup SC: flat faces, cup disc on the mask (seed 000 §3.3)"


class ThreeFingerPlanner(_GPABase):
    """FTF on every object (seed 000 §3.4)."""

    name = "three_finger"
    key_prefix = "ftf"
    kind = "three_finger"
    mode = "three_finger"
    summary = "GPA fast three fingers FTF: bounding cylinder, triples 120 deg apart (seed 000 §3.4)"


class ClusterPlanner(_GPABase):
    """Cluster on every object (seed 000 §3.5)."""

    name = "cluster"
    key_prefix = "cluster"
    kind = "two_finger"
    mode = "cluster"
    summary = "GPA Cluster two fingers: alpha-shape walls, quasi-parallel pairs (seed 000 §3.5)"


class BBoxPlanner(_GPABase):
    """BBox on every object (seed 000 §3.6)."""

    name = "bbox"
    key_prefix = "bbox"
    kind = "two_finger"
    mode = "bbox"
    summary = "GPA BBox two fingers: minimum-area rectangle walls at CoG height (seed 000 §3.6)"


GPA_PLANNERS = (GPAPlanner, SuctionPlanner, ThreeFingerPlanner, ClusterPlanner, BBoxPlanner)
