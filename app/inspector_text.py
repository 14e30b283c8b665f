"""The inspector's content as rows and as plain text (no viser): the browser's inspector and
`grasplab plan --explain KEY` both print it, so they agree.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from core.grasps import GraspSet, Prefilter

if TYPE_CHECKING:
    from app.records import Explanation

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


def explanation_text(rows: list[tuple[str, str]], explanation: Explanation) -> str:
    """The whole inspector as text: summary, features by group with ratings, the plots' data."""
    lines = [f"{name:<10} {value}" for name, value in rows]
    group = None
    for feature in explanation.features:
        if feature.group != group:
            group = feature.group
            lines.append(f"\n[{group}]")
        rating = feature.rating or ""
        value = f"{_value_text(feature.value)} {feature.unit}"
        lines.append(f"  {feature.name:<34} {value:>16}  {rating}")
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
