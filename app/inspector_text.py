"""The inspector's content as rows and as plain text (no viser): the browser's inspector and
`grasplab plan --explain KEY` both print it, so they agree.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from core.grasps import GraspSet, Prefilter

if TYPE_CHECKING:
    from app.contributions import ScoreBreakdown
    from app.records import Explanation, FeatureRow

LABEL_NAMES = {-1: "unlabeled", 0: "0 bad", 1: "1 mediocre", 2: "2 perfect"}
UNLABELED = -1


def label_text(label: int, source: str | None, by_source: dict[str, tuple[int, str]] | None) -> str:
    """The label line, e.g. "2 perfect (human; overrides auto 0)"."""
    text = LABEL_NAMES.get(label, str(label))
    if source:
        others = [f"{s} {v}" for s, (v, _) in sorted((by_source or {}).items()) if s != source]
        text += f" ({source}" + (f"; overrides {', '.join(others)}" if others else "") + ")"
    return text


def summary_rows(
    grasps: GraspSet, index: int, label: int, source: str | None, table_z: float,
    by_source: dict[str, tuple[int, str]] | None = None,
) -> list[tuple[str, str]]:
    """The inspector's header rows for one candidate."""
    contacts = grasps.contacts_world[index]
    heights = 1000.0 * (contacts[:, 2] - table_z)
    centre_height = 1000.0 * (grasps.T_world_grasp[index, 2, 3] - table_z)
    return [
        ("key", str(grasps.keys[index])),
        ("score", f"{grasps.scores[index]:.4g}"),
        ("quality", f"{grasps.quality[index]:.4g}"),
        ("label", label_text(label, source, by_source)),
        ("width", f"{1000 * grasps.width[index]:.1f} mm"),
        ("height", f"{centre_height:.1f} mm above the table (contacts {heights.min():.1f}–{heights.max():.1f} mm)"),
        ("prefilter", Prefilter(int(grasps.prefilter[index])).name.lower().replace("_", " ")),
    ]


def _value_text(value: float) -> str:
    return "nan" if not np.isfinite(value) else f"{value:.4g}"


def _interval_text(interval: tuple[float, float]) -> str:
    lo, hi = interval
    if not np.isfinite(lo):
        return f"≤ {hi:.3g}"
    if not np.isfinite(hi):
        return f"≥ {lo:.3g}"
    return f"{lo:.3g}–{hi:.3g}"


def band_text(row: FeatureRow) -> str:
    """A feature's indicator bands, e.g. "green 0.04–0.08 · yellow 0.01–0.04, 0.08–0.1 m"; "" without."""
    parts = []
    for name, band in (("green", row.green), ("yellow", row.yellow)):
        if band:
            parts.append(f"{name} " + ", ".join(_interval_text(i) for i in band))
    if not parts:
        return ""
    return " · ".join(parts) + (f" {row.unit}" if row.unit else "") + " · else red"


def explanation_text(
    rows: list[tuple[str, str]], explanation: Explanation, breakdown: ScoreBreakdown | None = None
) -> str:
    """The whole inspector as text: summary, the score's contributions, features by group with
    ratings, bands and meaning, the plots' data."""
    lines = [f"{name:<10} {value}" for name, value in rows]
    if breakdown is not None:
        lines.append("")
        lines.append(breakdown.text())
    group = None
    for feature in explanation.features:
        if feature.group != group:
            group = feature.group
            lines.append(f"\n[{group}]")
        rating = feature.rating or "no band"
        value = f"{_value_text(feature.value)} {feature.unit}"
        bands = band_text(feature)
        lines.append(f"  {feature.name:<34} {value:>16}  {rating:<7} {feature.meaning}" + (f" ({bands})" if bands else ""))
    lines.append(f"\ncontact line angle  {explanation.line_angle_deg:.1f} deg (image frame)")
    for image, operators in explanation.peaks.items():
        for operator, peaks in operators.items():
            angles = peaks.angles_deg
            shown = "  ".join(f"c{c + 1}: {_value_text(angles[c, 0])}, {_value_text(angles[c, 1])}" for c in range(2))
            lines.append(f"peaks {image:<9} {operator:<8} {shown} deg")
    for image, profile in explanation.profiles.items():
        values = profile.values
        lines.append(
            f"profile {image:<9} {len(values)} samples, range {_value_text(np.nanmin(values))}–"
            f"{_value_text(np.nanmax(values))}, jumps at {profile.jump_indices.tolist()} (threshold {profile.threshold:g})"
        )
    spheres = explanation.spheres
    for name, centre, count in zip(spheres.names, spheres.centres, spheres.counts):
        lines.append(
            f"sphere {name:<22} centre ({', '.join(f'{c:.3f}' for c in centre)}) m, "
            f"radius {1000 * spheres.radius:.0f} mm, {int(count)} points"
        )
    return "\n".join(lines)
