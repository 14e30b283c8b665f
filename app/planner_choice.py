"""The browser's planner choice: the registry planners the Planner panel offers, and what the
app needs of a non-edge-pair plan (issue 14).

The edge-pair planner keeps its own path in ``Services`` (sample size, the 42 features, the
pair inspector). The others run through ``core.planners.get_planner``; their sets carry
their own metric columns (GPA: ``core.planners.gpa.metric_registry``) and their own scores.
This module turns such a set into one every view can draw and store (finite contacts), gives
the inspector its rows (the candidate's metrics, and for GPA the object's mode and why), and
writes the picking order the panel shows. No viser here: panels render the strings.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from app.records import Explanation, FeatureRow, Spheres
from core.grasps import GraspSet, Prefilter
from core.scene import Scene

EDGE_PAIRS = "edge_pairs"
PLANNER_OPTIONS = (EDGE_PAIRS, "gpa", "suction", "three_finger", "cluster", "bbox", "centre_point", "cnn")
NO_ORDER = "Picking order: edge pairs rank candidates, not objects (choose a GPA planner)."


def uses_edge_pairs(planner: str) -> bool:
    """True for the planner whose sets carry the 42 features (the heuristic, the pair inspector)."""
    return planner == EDGE_PAIRS


def plan_registered(scene: Scene, planner: str, seed: int, progress=None) -> tuple[GraspSet, tuple]:
    """(browser-ready GraspSet, per-object reports) of a registry planner; reports are () when it has none."""
    from core.planners import get_planner

    if planner not in PLANNER_OPTIONS:
        raise ValueError(f"Planner: expected one of {PLANNER_OPTIONS}, got {planner!r}")
    chosen = get_planner(planner)
    if hasattr(chosen, "plan_with_report"):
        result = chosen.plan_with_report(scene, seed=seed, progress=progress)
        return drawable(result.grasps), tuple(result.objects)
    return drawable(chosen.plan(scene, seed=seed, progress=progress)), ()


def _fill_missing(rows: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(N, k, d) with every non-finite slot replaced by the row's previous finite slot (or 0)."""
    out = np.array(rows, dtype=np.float64, copy=True)
    if out.size == 0:
        return out
    finite = np.all(np.isfinite(out), axis=2)
    for j in range(out.shape[1]):
        if j == 0:
            out[~finite[:, 0], 0] = 0.0
            continue
        missing = ~finite[:, j]
        out[missing, j] = out[missing, j - 1]
    return out


def drawable(grasps: GraspSet) -> GraspSet:
    """The set with finite contacts: a suction row's empty slots repeat its cup point, a two-finger
    row's third slot its second contact (the glyphs, the contact line and the label store need
    finite contacts; the kind of each row is unchanged)."""
    if len(grasps) == 0 or np.all(np.isfinite(grasps.contacts_world)):
        return grasps
    from dataclasses import replace

    return replace(grasps, contacts_world=_fill_missing(grasps.contacts_world),
                   contacts_px=_fill_missing(np.asarray(grasps.contacts_px, dtype=np.float64)))


def metric_units() -> dict[str, str]:
    """Metric name -> unit of the GPA columns (for the colour legend)."""
    from core.planners.gpa import metric_registry

    return {info.name: info.unit for info in metric_registry()}


def _report_of(reports: Sequence, object_id: int):
    return next((r for r in reports if r.id == object_id), None)


def planner_explanation(grasps: GraspSet, key: str, reports: Sequence, table_z: float) -> Explanation:
    """The inspector's record of one candidate of a non-edge-pair set: its metric rows with
    units and bands; for GPA the ``mode`` row's meaning says the object's mode and why."""
    from core.planners.gpa import metric_registry

    index = grasps.index_of(key)
    registry = {info.name: info for info in metric_registry()}
    names = list(grasps.feature_names)
    values = grasps.features[index]
    report = None
    if "object_id" in names and np.isfinite(values[names.index("object_id")]):
        report = _report_of(reports, int(values[names.index("object_id")]))
    rows = []
    for name, value in zip(names, values):
        info = registry.get(name)
        value = float(value)
        meaning = info.meaning if info else name
        if name == "mode" and report is not None:
            from core.planners.gpa import reason_of

            reason = reason_of((report,), key)
            meaning = f"{report.mode or 'no grasp'}: {report.why}" + (
                f"; this candidate {'kept' if reason.kept else 'dropped'}: {reason.reason}" if reason else "")
        rating = info.rating(value) if info is not None and np.isfinite(value) else None
        rows.append(FeatureRow(name, info.group if info else grasps.planner, info.unit if info else "", meaning,
                               value, rating, tuple(info.green) if info else (), tuple(info.yellow) if info else ()))
    contacts = grasps.contacts_world[index]
    px = np.asarray(grasps.contacts_px[index], dtype=np.float64)
    return Explanation(
        key=str(key), contacts_px=np.nan_to_num(px[:2]).astype(np.int64), contacts_world=contacts[:2].copy(),
        width=float(grasps.width[index]), score=float(grasps.scores[index]),
        prefilter=Prefilter(int(grasps.prefilter[index])).name, line_angle_deg=0.0, patches={}, histograms={},
        peaks={}, profiles={}, spheres=Spheres((), np.zeros((0, 3)), 0.0, np.zeros(0)), features=tuple(rows),
        table_z=float(table_z),
    )


def picking_order_markdown(reports: Sequence, planner: str) -> str:
    """The picking order (seed 000 §3.1) as the panel shows it: one line per object, first pick first."""
    if uses_edge_pairs(planner):
        return NO_ORDER
    if not reports:
        return "Picking order: no objects found (no segments above the table)."
    lines = ["**Picking order** (g = (h + 1)·c·e·v, highest first):"]
    for report in reports:
        if report.pick_rank < 0 or report.order is None:
            lines.append(f"- object {report.id}: not planned: {report.why}")
            continue
        lines.append(
            f"{report.pick_rank + 1}. object {report.id}: g {report.order.g:.3f}, ρ {report.sphericity:.2f}, "
            f"φ {report.roundness:.2f}, irregularity {report.irregularity:.2f} → **{report.mode or 'no grasp'}**: "
            f"{report.why}; {report.candidates_line()}"
        )
    return "\n".join(lines)
