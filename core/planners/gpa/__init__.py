"""The Grasping Point Algorithm (seed 000 §3): picking order, shape, four planners, the decision.

- ``segments``: object segments (the scene's segmentation, else DBSCAN).
- ``order``: ``g = (h + 1) c e v`` (§3.1). ``shape``: rho and phi (§3.2).
- ``surfaces``: DBSCAN on xyz + normals, DBSCAN on xyz, RANSAC planes.
- ``suction`` SC (§3.3), ``three_finger`` FTF (§3.4), ``two_finger`` Cluster (§3.5) and BBox (§3.6).
- ``collisions``: the validation after each method. ``decision``: Fig. 2.
- ``metrics``: the named metric columns. ``planners``: the registry members.
- ``reasons``: why each considered candidate was kept or dropped (``ObjectReport.candidates``).
"""

from __future__ import annotations

from core.planners.gpa.candidate import candidate_kinds, candidate_modes
from core.planners.gpa.config import GPAConfig
from core.planners.gpa.decision import GPAResult, ObjectReport, plan_gpa
from core.planners.gpa.metrics import METRIC_NAMES, MODE_KINDS, MODES, metric_registry
from core.planners.gpa.planners import (
    GPA_PLANNERS,
    BBoxPlanner,
    ClusterPlanner,
    GPAPlanner,
    SuctionPlanner,
    ThreeFingerPlanner,
)
from core.planners.gpa.reasons import CandidateReason, reason_of, reasons_text

__all__ = [
    "GPA_PLANNERS",
    "METRIC_NAMES",
    "MODES",
    "MODE_KINDS",
    "BBoxPlanner",
    "CandidateReason",
    "ClusterPlanner",
    "GPAConfig",
    "GPAPlanner",
    "GPAResult",
    "ObjectReport",
    "SuctionPlanner",
    "ThreeFingerPlanner",
    "candidate_kinds",
    "candidate_modes",
    "metric_registry",
    "plan_gpa",
    "reason_of",
    "reasons_text",
]
