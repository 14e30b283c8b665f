"""Why a candidate scores what it scores: each feature's (or term's) share of its score (no viser).

For a linear ranker the score is ``Σ_f w_f (x_f − μ_f) / σ_f`` (``core.ranking.base``), so
feature f contributes ``w_f × its standardised value``; the contributions sum to the score.
For the heuristic (``core.features.heuristic``) the score is minus a weighted sum of six
penalty terms, and each term contributes ``−weight × penalty``; they sum to the score too.
The browser's inspector and ``grasplab plan --explain KEY`` both show this record.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.features import heuristic as h

TOP_K = 5  # contributions shown each way


@dataclass(frozen=True)
class Contribution:
    """One feature's (or heuristic term's) share of a candidate's score."""

    name: str
    value: float  # the raw feature value (the term's penalty for the heuristic)
    contribution: float  # its part of the score; positive raises it


@dataclass(frozen=True)
class ScoreBreakdown:
    """A candidate's score split into contributions that sum to it."""

    ranker: str
    kind: str  # "linear" | "heuristic"
    score: float
    terms: tuple[Contribution, ...]

    def top(self, k: int = TOP_K) -> tuple[tuple[Contribution, ...], tuple[Contribution, ...]]:
        """The ``k`` largest positive contributions (largest first) and the ``k`` most negative."""
        ups = sorted((t for t in self.terms if t.contribution > 0), key=lambda t: -t.contribution)[:k]
        downs = sorted((t for t in self.terms if t.contribution < 0), key=lambda t: t.contribution)[:k]
        return tuple(ups), tuple(downs)

    def text(self, k: int = TOP_K) -> str:
        """The breakdown as plain text (what ``plan --explain`` prints)."""
        what = "weight × standardised value" if self.kind == "linear" else "−weight × penalty term"
        lines = [f"score {self.score:.4g} ({self.ranker}; contributions are {what}, they sum to the score)"]
        ups, downs = self.top(k)
        for title, rows in (("raises it", ups), ("lowers it", downs)):
            lines.append(f"  {title}:" + ("" if rows else " none"))
            for row in rows:
                lines.append(f"    {row.contribution:+9.4f}  {row.name:<34} value {row.value:.4g}")
        return "\n".join(lines)


def linear_breakdown(
    ranker: str, coef: npt.ArrayLike, mean: npt.ArrayLike, scale: npt.ArrayLike, x: npt.ArrayLike,
    names: Sequence[str],
) -> ScoreBreakdown:
    """Contributions ``coef_f × (x_f − mean_f) / scale_f`` of one candidate's (F,) features."""
    x_arr = np.asarray(x, dtype=np.float64)
    parts = np.asarray(coef, dtype=np.float64) * (x_arr - np.asarray(mean, dtype=np.float64)) / np.asarray(
        scale, dtype=np.float64
    )
    terms = tuple(Contribution(str(n), float(v), float(c)) for n, v, c in zip(names, x_arr, parts))
    return ScoreBreakdown(ranker, "linear", float(np.nansum(parts)), terms)


def model_breakdown(ranker: str, model: object, x: npt.ArrayLike, feature_names: Sequence[str]) -> ScoreBreakdown | None:
    """The breakdown of a fitted linear ranker (``coef_``, ``scaler_mean_``, ``scaler_scale_``),
    or None for a model without them. ``x`` is (F,) in ``feature_names`` order."""
    coef = getattr(model, "coef_", None)
    mean = getattr(model, "scaler_mean_", None)
    scale = getattr(model, "scaler_scale_", None)
    if coef is None or mean is None or scale is None:
        return None
    names = [str(n) for n in getattr(model, "feature_names_in_", feature_names)]
    columns = [list(feature_names).index(n) for n in names]
    return linear_breakdown(ranker, coef, mean, scale, np.asarray(x, dtype=np.float64)[columns], names)


def heuristic_breakdown(x: npt.ArrayLike, feature_names: Sequence[str]) -> ScoreBreakdown:
    """The heuristic's six terms for one candidate's (F,) features (``core.features.heuristic``)."""
    values = np.asarray(x, dtype=np.float64)
    names = list(feature_names)

    def column(name: str) -> float:
        return float(values[names.index(name)])

    penalties = {
        "angle": float(np.mean([column(n) for n in h.ANGLE_TERM_NAMES])) / h.ANGLE_SCALE,
        "width": column("dist_3d_from_optimal") / h.WIDTH_SCALE,
        "jumps": column("line_depth_jumps"),
        "range": column("line_depth_range") / h.DEPTH_RANGE_SCALE,
        "spheres": float(np.log1p(column("sphere_c1") + column("sphere_c2") + column("sphere_palm"))) / h.SPHERE_SCALE,
        "low": max(0.0, h.LOW_HEIGHT - min(column("height_c1"), column("height_c2"))) / h.LOW_HEIGHT,
    }
    labels = {
        "angle": "angle (mean depth-gradient peak)", "width": "width (distance from optimal)",
        "jumps": "depth jumps along the line", "range": "depth range along the line",
        "spheres": "points in the spheres", "low": "low contact",
    }
    terms = tuple(
        Contribution(labels[term], penalty, -h.WEIGHTS[term] * penalty) for term, penalty in penalties.items()
    )
    return ScoreBreakdown("heuristic", "heuristic", float(sum(t.contribution for t in terms)), terms)


def breakdown_of(ranker: str, model: object | None, features: npt.ArrayLike, feature_names: Sequence[str]) -> ScoreBreakdown | None:
    """The breakdown of one candidate's (F,) features under a ranker: the heuristic's terms when
    ``model`` is None, a linear model's contributions otherwise (None if it has none)."""
    if model is None:
        return heuristic_breakdown(features, feature_names)
    return model_breakdown(ranker, model, features, feature_names)
