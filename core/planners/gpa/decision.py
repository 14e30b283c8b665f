"""The GPA decision flow (seed 000 §3, Fig. 2) and the single-mode runs behind each planner.

For every object, in picking order (§3.1): sphericity and roundness (§3.2) decide
round (FTF, §3.4) or not (SC, §3.3). If that mode finds no grasp, or its best valid
grasp's quality is below ``GPAConfig.min_quality``, two fingers: Cluster (§3.5) for
objects of large flat faces (low irregularity), else BBox (§3.6); the other
two-finger planner is our last resort (the seed stops there). After each method the
candidates are validated against collisions (§3) and colliding ones kept, marked, at
the end. Every object gets a report: its terms, the mode chosen and why, or why none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from core.grasps import GraspSet, Prefilter
from core.planners.base import Progress
from core.planners.gpa.candidate import Candidate, to_grasp_set
from core.planners.gpa.collisions import mark_collisions
from core.planners.gpa.config import GPAConfig
from core.planners.gpa.metrics import MODE_KINDS, MODES
from core.planners.gpa.order import OrderTerms, picking_order
from core.planners.gpa.reasons import CandidateReason, DropLog
from core.planners.gpa.segments import ObjectSegment, SceneSegments, scene_segments
from core.planners.gpa.shape import roundness, sphericity
from core.planners.gpa.suction import suction_candidates
from core.planners.gpa.surfaces import Surface, find_surfaces_many, irregularity
from core.planners.gpa.three_finger import three_finger_candidates
from core.planners.gpa.two_finger import bbox_candidates, cluster_candidates
from core.scene import Scene

COLLIDING_PENALTY = 100.0  # subtracted from a colliding candidate's score, so valid ones rank first


@dataclass
class ObjectReport:
    """What GPA found for one object.

    Attributes:
        id: segment id.
        n_points: its points after thinning.
        pick_rank: place in the picking order (0 = first), or -1 when not planned.
        order: the terms of eq. (1), or None when not planned.
        sphericity, roundness, irregularity: §3.2 and §3 (NaN when not planned).
        round: whether FTF was the first choice.
        mode: the mode whose grasps were kept ("" when none).
        why: one line: why this mode, or why the object has no grasp.
        attempts: (mode, outcome) of each mode tried, in order.
        n_candidates: candidates kept; n_colliding: of them, colliding.
        dropped: reasons of the candidates dropped while planning, with counts.
        candidates: every candidate considered, kept or dropped, with its reason
            (``reasons.CandidateReason``; keys as in the GraspSet).
    """

    id: int
    n_points: int
    pick_rank: int = -1
    order: OrderTerms | None = None
    sphericity: float = float("nan")
    roundness: float = float("nan")
    irregularity: float = float("nan")
    round: bool = False
    mode: str = ""
    why: str = ""
    attempts: list[tuple[str, str]] = field(default_factory=list)
    n_candidates: int = 0
    n_colliding: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    candidates: list[CandidateReason] = field(default_factory=list)

    def summary(self) -> str:
        """One line for ``grasplab plan`` and the browser: order terms, shape, mode and why, and
        the candidates kept (valid / colliding) and dropped (by reason)."""
        if self.pick_rank < 0 or self.order is None:
            return f"object {self.id}: not planned: {self.why}"
        return (
            f"object {self.id}: pick #{self.pick_rank + 1} (g {self.order.g:.3f}), rho {self.sphericity:.2f}, "
            f"phi {self.roundness:.2f}, irregularity {self.irregularity:.2f} -> "
            f"{self.mode or 'no grasp'}: {self.why}; {self.candidates_line()}"
        )

    def candidates_line(self) -> str:
        """"kept 12 (3 colliding); dropped: cup disc off the face 40, ..." (most common first)."""
        kept = f"kept {self.n_candidates}" + (f" ({self.n_colliding} colliding)" if self.n_colliding else "")
        if not self.dropped:
            return kept
        reasons = sorted(self.dropped.items(), key=lambda item: (-item[1], item[0]))
        return kept + "; dropped: " + ", ".join(f"{reason} {count}" for reason, count in reasons)


@dataclass(frozen=True, eq=False)
class GPAResult:
    """A GPA plan: the candidates and a report per object (picking order first)."""

    grasps: GraspSet
    objects: tuple[ObjectReport, ...]
    source: str

    def reasons(self) -> tuple[CandidateReason, ...]:
        """Every considered candidate's reason, object by object in picking order."""
        return tuple(reason for report in self.objects for reason in report.candidates)


@dataclass
class _ObjectContext:
    obj: ObjectSegment
    surfaces: list[Surface]
    report: ObjectReport
    considered: list[tuple[str, str, bool, str]] = field(default_factory=list)  # (key, mode, kept, reason)

    def record_drops(self, mode: str, dropped: DropLog) -> None:
        self.considered += [(subject, mode, False, reason) for subject, reason in dropped.entries]

    def record(self, mode: str, candidates: list[Candidate], kept: bool, reason: str | None = None) -> None:
        """Each candidate kept (reason: valid with its quality, or colliding) or dropped for ``reason``."""
        for c in candidates:
            if reason is not None:
                self.considered.append((c.key, mode, kept, reason))
            elif c.prefilter == Prefilter.OK:
                self.considered.append((c.key, mode, kept, f"valid, quality {c.quality:.2f}"))
            else:
                self.considered.append((c.key, mode, kept, f"colliding: {c.note or 'marked'}"))


def run_mode(mode: str, ctx: _ObjectContext, scene: Scene, segments: SceneSegments, config: GPAConfig,
             dropped: DropLog) -> list[Candidate]:
    """One mode's candidates of one object, collision-marked, best first."""
    if mode == "suction":
        candidates = suction_candidates(ctx.obj, ctx.surfaces, config.suction, dropped, config.segments.voxel)
    elif mode == "three_finger":
        candidates = three_finger_candidates(ctx.obj, scene.table_z, config.three_finger, dropped)
    elif mode == "cluster":
        candidates = cluster_candidates(ctx.obj, ctx.surfaces, scene.table_z, config.two_finger,
                                        config.two_finger_planner, dropped)
    elif mode == "bbox":
        candidates = bbox_candidates(ctx.obj, scene.table_z, config.two_finger, config.two_finger_planner, dropped,
                                     config.segments.voxel)
    else:
        raise ValueError(f"mode: expected one of {MODES}, got {mode!r}")
    mark_collisions(candidates, segments.scene_points, config.two_finger, config.suction.cup_radius,
                    config.collision)
    candidates.sort(key=lambda c: (c.prefilter != Prefilter.OK, -c.quality, c.key))
    return candidates


def _contexts(scene: Scene, config: GPAConfig, seed: int) -> tuple[SceneSegments, list[_ObjectContext]]:
    segments = scene_segments(scene, config.segments)
    order = picking_order(segments, scene.table_z, config.order)
    rank = {terms.id: i for i, terms in enumerate(order)}
    terms_by_id = {terms.id: terms for terms in order}
    usable = [obj for obj in segments.objects if not obj.reason]
    found = find_surfaces_many([(obj.points, obj.normals) for obj in usable], config.surfaces, seed)
    surfaces_of = {obj.id: s for obj, s in zip(usable, found, strict=True)}
    contexts = []
    for obj in segments.objects:
        report = ObjectReport(obj.id, len(obj.points))
        if obj.reason:
            report.why = obj.reason
            contexts.append(_ObjectContext(obj, [], report))
            continue
        surfaces = surfaces_of[obj.id]
        report.pick_rank, report.order = rank[obj.id], terms_by_id[obj.id]
        report.sphericity = sphericity(obj.normals, config.shape.normal_bins)
        report.roundness = roundness(obj.points)
        report.irregularity = irregularity(surfaces, len(obj.points), config.shape.large_face_share)
        report.round = (report.sphericity >= config.shape.min_sphericity
                        and report.roundness >= config.shape.min_roundness)
        contexts.append(_ObjectContext(obj, surfaces, report))
    contexts.sort(key=lambda c: (c.report.pick_rank < 0, c.report.pick_rank, c.obj.id))
    return segments, contexts


def decision_chain(report: ObjectReport, config: GPAConfig) -> tuple[str, ...]:
    """The modes GPA tries for an object, in order (Fig. 2 plus our last resort)."""
    first = "three_finger" if report.round else "suction"
    flat = report.irregularity <= config.shape.max_irregularity
    two = ("cluster", "bbox") if flat else ("bbox", "cluster")
    return (first, *two)


def _reason_for_first_choice(report: ObjectReport, config: GPAConfig) -> str:
    shape = config.shape
    if report.round:
        return f"round (rho {report.sphericity:.2f} >= {shape.min_sphericity}, phi {report.roundness:.2f} >= {shape.min_roundness})"
    why = []
    if report.sphericity < shape.min_sphericity:
        why.append(f"rho {report.sphericity:.2f} < {shape.min_sphericity}")
    if report.roundness < shape.min_roundness:
        why.append(f"phi {report.roundness:.2f} < {shape.min_roundness}")
    return "not round (" + ", ".join(why) + ")"


def _outcome(candidates: list[Candidate], dropped: DropLog, min_quality: float | None) -> str:
    """"" when the mode's grasps are accepted, else why not."""
    if not candidates:
        top = dropped.most_common(1)
        return "no grasp" + (f" ({top[0][0]})" if top else "")
    valid = [c for c in candidates if c.prefilter == Prefilter.OK]
    if not valid:
        return f"all {len(candidates)} grasps collide"
    if min_quality is not None and valid[0].quality < min_quality:
        return f"best quality {valid[0].quality:.2f} < {min_quality}"
    return ""


def plan_gpa(
    scene: Scene,
    config: GPAConfig | None = None,
    mode: str | None = None,
    seed: int = 0,
    progress: Progress | None = None,
    limit: int | None = -1,
) -> GPAResult:
    """Plan a scene with the decision flow (``mode`` None) or with one mode on every object.

    Args:
        scene: the scene.
        config: the planners' configuration (defaults: ``GPAConfig()``).
        mode: None for the decision flow, else one of ``metrics.MODES``.
        seed: seeds RANSAC.
        progress: ``progress(fraction, message)``.
        limit: candidates kept per object; -1 = ``config.max_candidates_per_object``, None = all.

    Returns:
        GPAResult: its GraspSet's planner is ``gpa`` or the mode's planner name; its
        ``scores`` rank the first-picked object's best valid grasp first.
    """
    config = config or GPAConfig()
    if mode is not None and mode not in MODES:
        raise ValueError(f"mode: expected one of {MODES}, got {mode!r}")
    limit = config.max_candidates_per_object if limit == -1 else limit
    if progress:
        progress(0.0, "segments and picking order")
    segments, contexts = _contexts(scene, config, seed)
    planned = [c for c in contexts if c.report.pick_rank >= 0]
    kept: list[Candidate] = []
    for done, ctx in enumerate(planned):
        if progress:
            progress(0.1 + 0.9 * done / max(len(planned), 1), f"object {ctx.obj.id}")
        candidates = _plan_object(ctx, scene, segments, config, mode)
        if limit is not None:
            ctx.record(ctx.report.mode, candidates[limit:], False, f"not among the object's {limit} best")
            candidates = candidates[:limit]
        ctx.record(ctx.report.mode, candidates, True)
        ctx.report.n_candidates = len(candidates)
        ctx.report.n_colliding = sum(c.prefilter != Prefilter.OK for c in candidates)
        r = ctx.report
        for c in candidates:
            c.metrics.update(object_id=r.id, pick_rank=r.pick_rank, order_g=r.order.g, sphericity=r.sphericity,
                             roundness=r.roundness, irregularity=r.irregularity)
        kept += candidates
    if progress:
        progress(1.0, "done")
    planner = "gpa" if mode is None else PLANNER_OF_MODE[mode]
    n_objects = len(planned)
    prefix = "gpa:" if mode is None else ""
    for ctx in contexts:
        # one reason per key: a kept candidate's, else the first drop (a face's centroid cell can
        # repeat a skeleton cell, two cells can round to the same millimetre)
        first: dict[str, tuple[str, str, bool, str]] = {}
        for entry in ctx.considered:
            if entry[0] not in first or (entry[2] and not first[entry[0]][2]):
                first[entry[0]] = entry
        ctx.report.candidates = [CandidateReason(prefix + key, ctx.obj.id, m, k, why)
                                 for key, m, k, why in first.values()]
    if mode is None:
        for c in kept:
            c.key = f"gpa:{c.key}"
    kind = MODE_KINDS[mode] if mode is not None else (MODE_KINDS[kept[0].mode] if kept else "two_finger")
    grasps = to_grasp_set(planner, scene, kept, kind)
    if len(grasps):
        rank = grasps.features[:, grasps.feature_names.index("pick_rank")].astype(np.float64)
        penalty = np.where(grasps.prefilter != Prefilter.OK, COLLIDING_PENALTY, 0.0)
        grasps = grasps.with_scores(grasps.quality + (n_objects - rank) - penalty)
    return GPAResult(grasps, tuple(c.report for c in contexts), segments.source)


PLANNER_OF_MODE = {"suction": "suction", "three_finger": "three_finger", "cluster": "cluster", "bbox": "bbox"}


def _plan_object(ctx: _ObjectContext, scene: Scene, segments: SceneSegments, config: GPAConfig,
                 mode: str | None) -> list[Candidate]:
    report = ctx.report
    if mode is not None:
        dropped = DropLog()
        candidates = run_mode(mode, ctx, scene, segments, config, dropped)
        ctx.record_drops(mode, dropped)
        outcome = _outcome(candidates, dropped, None)
        report.attempts.append((mode, outcome or "ok"))
        report.dropped = dict(dropped)
        report.mode = mode if candidates else ""
        report.why = outcome or f"{mode} planner"
        return candidates
    first_reason = _reason_for_first_choice(report, config)
    all_dropped: DropLog = DropLog()
    failures: list[str] = []
    for step, attempt in enumerate(decision_chain(report, config)):
        dropped = DropLog()
        candidates = run_mode(attempt, ctx, scene, segments, config, dropped)
        all_dropped.update(dropped)
        ctx.record_drops(attempt, dropped)
        outcome = _outcome(candidates, dropped, config.min_quality)
        report.attempts.append((attempt, outcome or "ok"))
        if outcome:
            ctx.record(attempt, candidates, False, f"{attempt} not taken: {outcome}")
        if not outcome:
            report.mode = attempt
            if step == 0:
                report.why = first_reason
            else:
                flat = report.irregularity <= config.shape.max_irregularity
                surface = "large flat faces" if flat else "irregular"
                report.why = f"{'; '.join(failures)}; {surface} (irregularity {report.irregularity:.2f})"
            report.dropped = dict(all_dropped)
            return candidates
        failures.append(f"{attempt}: {outcome}")
    report.dropped = dict(all_dropped)
    report.why = "; ".join(failures)
    return []


def select_keys(result: GPAResult, keys: Sequence[str]) -> GraspSet:
    """The candidates of ``result`` with exactly these keys, in order (ValueError naming a missing key)."""
    grasps = result.grasps
    index = {str(k): i for i, k in enumerate(grasps.keys)}
    missing = [k for k in keys if str(k) not in index]
    if missing:
        raise ValueError(f"key {missing[0]!r}: no such {grasps.planner} candidate in scene")
    return grasps.subset(np.array([index[str(k)] for k in keys], dtype=np.intp))
