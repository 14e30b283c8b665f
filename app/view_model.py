"""What the inspection view shows, computed from a GraspSet: colours, legends and filter masks.

No viser here, so every rule is unit-tested without a browser.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.colormap import (
    GREEN,
    GREY,
    LABEL_COLORS,
    RED,
    UNLABELED,
    YELLOW,
    map_categories,
    map_values,
)
from core.grasps import GraspSet, Prefilter

COLOR_SCORE = "score"
COLOR_QUALITY = "quality"
COLOR_LABEL = "label"
COLOR_PREFILTER = "prefilter"
BASE_COLOR_OPTIONS = (COLOR_SCORE, COLOR_QUALITY, COLOR_LABEL, COLOR_PREFILTER)
PREFILTER_COLORS = {
    int(Prefilter.OK): GREEN,
    int(Prefilter.TOO_NARROW): YELLOW,
    int(Prefilter.TOO_LOW): (230, 120, 30),
    int(Prefilter.COLLIDING): RED,
    int(Prefilter.OUTSIDE_WORKSPACE): GREY,
}
LABEL_FILTERS = ("all", "labeled", "unlabeled")


@dataclass(frozen=True)
class Legend:
    """What the legend shows for the current colour-by."""

    title: str
    kind: str  # "continuous" or "categorical"
    lo: float = 0.0
    hi: float = 1.0
    unit: str = ""
    categories: tuple[tuple[str, tuple[int, int, int]], ...] = ()


@dataclass
class FilterState:
    """The inspection view's filters; they combine as one mask.

    ``top_n`` keeps the N best-scored candidates among those the other filters pass
    (0 means no limit).
    """

    top_n: int = 0
    range_feature: str | None = None
    range_lo: float = -np.inf
    range_hi: float = np.inf
    labels: str = "all"
    hide_prefiltered: bool = False
    extra: dict[str, object] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return {
            "top_n": self.top_n,
            "range_feature": self.range_feature,
            "range_lo": None if not np.isfinite(self.range_lo) else self.range_lo,
            "range_hi": None if not np.isfinite(self.range_hi) else self.range_hi,
            "labels": self.labels,
            "hide_prefiltered": self.hide_prefiltered,
        }

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> FilterState:
        lo, hi = data.get("range_lo"), data.get("range_hi")
        labels = data.get("labels", "all")
        return cls(
            top_n=int(data.get("top_n", 0) or 0),  # type: ignore[arg-type]
            range_feature=data.get("range_feature"),  # type: ignore[arg-type]
            range_lo=-np.inf if lo is None else float(lo),  # type: ignore[arg-type]
            range_hi=np.inf if hi is None else float(hi),  # type: ignore[arg-type]
            labels=labels if labels in LABEL_FILTERS else "all",  # type: ignore[arg-type]
            hide_prefiltered=bool(data.get("hide_prefiltered", False)),
        )


def color_options(grasps: GraspSet) -> tuple[str, ...]:
    """Everything colour-by can choose: score, quality, label, prefilter, then each feature."""
    return BASE_COLOR_OPTIONS + tuple(grasps.feature_names)


def feature_column(grasps: GraspSet, name: str) -> npt.NDArray[np.float64]:
    """(N,) values of one feature by its registry name."""
    try:
        column = list(grasps.feature_names).index(name)
    except ValueError as exc:
        raise ValueError(f"colour-by: unknown feature {name!r}") from exc
    return grasps.features[:, column].astype(np.float64)


def candidate_colors(
    grasps: GraspSet,
    labels: npt.NDArray[np.int64],
    color_by: str,
    units: dict[str, str] | None = None,
) -> tuple[npt.NDArray[np.uint8], Legend]:
    """Colour every candidate by ``color_by``.

    Args:
        grasps: the N candidates.
        labels: (N,) current labels, -1 where unlabeled.
        color_by: one of :func:`color_options`.
        units: feature name → unit, for the legend.

    Returns:
        (N, 3) uint8 colours and the legend describing them.
    """
    if color_by == COLOR_LABEL:
        colors = map_categories(labels, LABEL_COLORS, default=GREY)
        categories = (("0 bad", RED), ("1 mediocre", YELLOW), ("2 perfect", GREEN), ("unlabeled", GREY))
        return colors, Legend("label", "categorical", categories=categories)
    if color_by == COLOR_PREFILTER:
        colors = map_categories(grasps.prefilter.astype(np.int64), PREFILTER_COLORS)
        categories = tuple((Prefilter(code).name.lower().replace("_", " "), c) for code, c in PREFILTER_COLORS.items())
        return colors, Legend("prefilter", "categorical", categories=categories)
    if color_by == COLOR_SCORE:
        values, unit = grasps.scores, ""
    elif color_by == COLOR_QUALITY:
        values, unit = grasps.quality, ""
    else:
        values, unit = feature_column(grasps, color_by), (units or {}).get(color_by, "")
    colors, lo, hi = map_values(values)
    return colors, Legend(color_by, "continuous", lo=lo, hi=hi, unit=unit)


def score_rank(grasps: GraspSet) -> npt.NDArray[np.intp]:
    """(N,) rank of each candidate by score, 0 = best (ties broken by key)."""
    rank = np.empty(len(grasps), dtype=np.intp)
    rank[grasps.order()] = np.arange(len(grasps))
    return rank


def filter_mask(grasps: GraspSet, labels: npt.NDArray[np.int64], state: FilterState) -> npt.NDArray[np.bool_]:
    """(N,) bool: the candidates the filters let through."""
    mask = np.ones(len(grasps), dtype=bool)
    if state.range_feature:
        values = feature_column(grasps, state.range_feature)
        mask &= (values >= state.range_lo) & (values <= state.range_hi)
    if state.labels == "labeled":
        mask &= labels != UNLABELED
    elif state.labels == "unlabeled":
        mask &= labels == UNLABELED
    if state.hide_prefiltered:
        mask &= grasps.prefilter == int(Prefilter.OK)
    if state.top_n > 0 and mask.sum() > state.top_n:
        order = grasps.order()
        passing = order[mask[order]]
        keep = np.zeros_like(mask)
        keep[passing[: state.top_n]] = True
        mask = keep
    return mask


def filtered_order(grasps: GraspSet, mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.intp]:
    """Indices of the shown candidates, best score first: the order next/previous walk."""
    order = grasps.order()
    return order[mask[order]]


def count_line(shown: int, total: int) -> str:
    """The count line, e.g. "showing 812 of 10,000"."""
    return f"showing {shown:,} of {total:,}"


def plan_note(
    sample_size: int, seed: int, server: tuple[int, int], asked: tuple[int, int] | None, labeler: str | None,
    labels_joined: bool = True, typed: tuple[int, int] | None = None,
) -> str:
    """Why the planner ran at this sample size and seed, for the line under Re-plan.

    Args:
        sample_size, seed: the settings of the shown plan.
        server: the server's (sample size, seed), ``grasplab serve --sample/--seed``.
        asked: what this page last asked for with Re-plan (None: never).
        labeler: who is signed in; a plan that is neither the server's nor asked for here
            was restored from where they left off (issue 13 §1).
        labels_joined: the plan carries every labeled candidate of the scene, also those
            the sample missed (the edge-pair planner).
        typed: the (sample size, seed) in the boxes as the server has them, when they differ
            from the shown plan's: the note says Re-plan will plan at them.
    """
    settings = f"Sample {sample_size:,} · seed {seed}"
    if (sample_size, seed) == server:
        why = "the server's settings (`grasplab serve --sample`, `--seed`)"
    elif asked == (sample_size, seed):
        why = "your Re-plan"
    elif labeler is not None:
        why = f"where {labeler} left off (the server starts at {server[0]:,} · seed {server[1]})"
    else:
        why = f"not the server's {server[0]:,} · seed {server[1]}"
    text = f"{settings}: {why}."
    if labels_joined:
        text += " Labeled candidates the sample missed are added to it: every label shows."
    if typed is not None and typed != (sample_size, seed):
        text += f"  \n**Typed: sample {typed[0]:,} · seed {typed[1]}.** Re-plan (or Enter) plans at them."
    return text
