"""Choosing a ranker: candidate estimators, leave-one-scene-out comparison, the final fit.

`grasplab train` and the browser's Train button both call :func:`select_ranker`, which
returns a :class:`TrainReport`: the same rule for when the table is held-out figures,
the same table, and the ranker to save (the user's pick, by default the best held-out).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from sklearn.base import clone

from core.ranking.cv import CVRow, format_cv_table, leave_one_scene_out
from core.ranking.dataset import TrainingData
from core.ranking.heuristic import HeuristicRanker
from core.ranking.metrics import NDCG_K, ndcg_per_group, top1_precision
from core.ranking.ndcg_svm import NDCGRankSVM
from core.ranking.pairwise import PairwiseRankSVM
from core.ranking.pointwise import PointwiseRanker

logger = logging.getLogger(__name__)

ALL_RANKERS = ("ndcg", "pairwise", "pointwise", "heuristic")
RANKER_CLASSES = {"ndcg": NDCGRankSVM, "pairwise": PairwiseRankSVM, "pointwise": PointwiseRanker}
CV_MIN_SCENES = 3  # leave-one-scene-out from this many labeled scenes on (fewer: training fit only)
PREFERRED_RANKER = "ndcg"  # seed 001 §3.5: saved by default when there are no held-out figures
CVMode = Literal["auto", "loso", "none"]


@dataclass(frozen=True)
class TrainReport:
    """One training run's report: the table, which ranker was saved, and why.

    Attributes:
        rows: one row per candidate ranker, in candidate order. Held-out
            (leave-one-scene-out) figures when ``cross_validated``; otherwise each ranker
            scored on its own training data (``n_folds`` = 0), which says how well it
            fits the labels, not how it generalises.
        cross_validated: whether ``rows`` are held-out figures.
        note: one line saying which of the two the table is, for the user.
        best: the best held-out row's ranker (None without cross-validation).
        chosen: the ranker refitted on all the data (``model``): the user's pick, by
            default ``best`` (without cross-validation: ``ndcg``, else the first).
        model: the chosen ranker fitted on every labeled candidate.
        n_scenes, n_candidates: what it was trained on.
        k: the NDCG cut-off.
    """

    rows: tuple[CVRow, ...]
    cross_validated: bool
    note: str
    best: str | None
    chosen: str
    model: object
    n_scenes: int
    n_candidates: int
    k: int

    def table(self) -> str:
        """The fixed-width table of the rows (:func:`core.ranking.cv.format_cv_table`)."""
        return format_cv_table(self.rows)

    def as_dict(self) -> dict[str, object]:
        """A JSON-ready summary (without the model)."""
        return {
            "rows": [row.as_dict() for row in self.rows],
            "cross_validated": self.cross_validated,
            "note": self.note,
            "best": self.best,
            "chosen": self.chosen,
            "n_scenes": self.n_scenes,
            "n_candidates": self.n_candidates,
            "k": self.k,
        }


def select_ranker(
    data: TrainingData,
    rankers: Sequence[str] = ALL_RANKERS,
    C: Sequence[float] = (),
    k: int = NDCG_K,
    save: str | None = None,
    cv: CVMode = "auto",
    strict: bool = False,
) -> TrainReport:
    """Compare rankers on labeled candidates and fit the one to save: the Train button and `grasplab train`.

    Args:
        data: the labeled candidates, one group per scene.
        rankers: ranker kinds to compare (see :data:`ALL_RANKERS`).
        C: regularisation values; several form a grid (rows named ``"ndcg C=10"``).
        k: the NDCG cut-off (seed 001: 10).
        save: the row to fit and save; None picks the best held-out row (without
            cross-validation: ``ndcg`` when compared, else the first row).
        cv: ``"auto"``: leave-one-scene-out when at least :data:`CV_MIN_SCENES` scenes
            are labeled, otherwise training fit only; ``"loso"`` or ``"none"`` force one.
        strict: raise instead of leaving out a heuristic that cannot run on the data.

    Raises:
        ValueError: ``save`` is not one of the rows, or ``cv="loso"`` with one scene.
    """
    candidates = ranker_candidates(data, rankers, C, k, strict=strict)
    if not candidates:
        raise ValueError(f"--ranker: none of {list(rankers)} can be trained on {data.source}")
    if save is not None and save not in candidates:
        raise ValueError(f"save: expected one of the compared rankers {list(candidates)}, got {save!r}")
    n_scenes = data.n_groups
    cross_validated = cv == "loso" or (cv == "auto" and n_scenes >= CV_MIN_SCENES)
    if cross_validated:
        rows = tuple(leave_one_scene_out(candidates, data.X, data.y, data.groups, list(data.feature_names), k))
        best: str | None = best_ranker(rows)
        note = f"leave-one-scene-out over {n_scenes} scenes: each row is scored on scenes it was not trained on"
    else:
        rows = training_rows(data, candidates, k)
        best = None
        reason = f"fewer than {CV_MIN_SCENES} labeled scenes" if cv == "auto" else "--cv none"
        note = (
            f"training fit only ({reason}; {n_scenes} scene{'s' if n_scenes != 1 else ''}): "
            "each row is scored on its own training labels, not on held-out scenes"
        )
    if save is not None:
        chosen = save
    elif best is not None:
        chosen = best
    else:
        chosen = PREFERRED_RANKER if PREFERRED_RANKER in candidates else next(iter(candidates))
    model = candidates[chosen].fit(data.X, data.y, data.groups, feature_names=list(data.feature_names))  # type: ignore[attr-defined]
    return TrainReport(
        rows=rows,
        cross_validated=cross_validated,
        note=note,
        best=best,
        chosen=chosen,
        model=model,
        n_scenes=n_scenes,
        n_candidates=len(data.y),
        k=k,
    )


@dataclass(frozen=True)
class TrainingOutcome:
    """What a training run produced.

    Attributes:
        rows: the leave-one-scene-out table (empty without cross-validation).
        selected: the name of the chosen candidate.
        model: the chosen candidate refitted on all the data (None if not refitted).
    """

    rows: tuple[CVRow, ...]
    selected: str
    model: object | None


def ranker_candidates(
    data: TrainingData, kinds: Sequence[str], C: Sequence[float] = (), k: int = NDCG_K, strict: bool = False
) -> dict[str, object]:
    """name -> unfitted estimator, one per (ranker kind, C).

    The heuristic needs its named feature columns; when the data lacks them it is left
    out with a warning (or, with ``strict``, the error is raised).
    """
    candidates: dict[str, object] = {}
    for kind in kinds:
        if kind == "heuristic":
            heuristic = HeuristicRanker(feature_names=list(data.feature_names), k=k)
            try:
                heuristic.fit(data.X, data.y, data.groups)
            except (ImportError, ValueError) as exc:
                if strict:
                    raise
                logger.warning("heuristic ranker left out: %s", exc)
                continue
            candidates["heuristic"] = HeuristicRanker(feature_names=list(data.feature_names), k=k)
            continue
        if kind not in RANKER_CLASSES:
            raise ValueError(f"ranker: expected one of {(*RANKER_CLASSES, 'heuristic')}, got {kind!r}")
        for value in C or (None,):
            name = kind if value is None else f"{kind} C={value:g}"
            params = {"k": k} if value is None else {"k": k, "C": value}
            candidates[name] = RANKER_CLASSES[kind](**params)
    return candidates


def best_ranker(rows: Sequence[CVRow]) -> str:
    """The row with the best held-out NDCG@k (ties: better top-1 precision)."""
    scored = [row for row in rows if row.ndcg_mean == row.ndcg_mean]  # not NaN
    if not scored:
        raise ValueError("cv: no held-out scene has a label above 0, so no ranker can be chosen")
    return max(scored, key=lambda row: (row.ndcg_mean, row.top1_precision)).ranker


def train_and_select(
    data: TrainingData,
    candidates: dict[str, object],
    cross_validate: bool,
    k: int = NDCG_K,
    refit: bool = True,
    prefer: str | None = None,
) -> TrainingOutcome:
    """Compare the candidates by leave-one-scene-out (if asked) and refit the chosen one.

    Args:
        data: the labeled candidates.
        candidates: name -> unfitted estimator (see :func:`ranker_candidates`).
        cross_validate: run leave-one-scene-out and choose the best row.
        k: the NDCG cut-off.
        refit: fit the chosen candidate on all the data.
        prefer: choose this candidate instead of the best row (it is still evaluated).
    """
    rows: tuple[CVRow, ...] = ()
    names = list(data.feature_names)
    if cross_validate:
        rows = tuple(leave_one_scene_out(candidates, data.X, data.y, data.groups, names, k))
        selected = prefer if prefer in candidates else best_ranker(rows)
    else:
        if len(candidates) != 1 and prefer not in candidates:
            raise ValueError(
                f"--ranker/--C: {len(candidates)} candidates ({', '.join(candidates)}) but no --cv "
                "to choose between them; pick one ranker and one C, or add --cv loso"
            )
        selected = prefer if prefer in candidates else next(iter(candidates))
    model = None
    if refit:
        model = candidates[selected].fit(data.X, data.y, data.groups, feature_names=names)  # type: ignore[attr-defined]
    return TrainingOutcome(rows=rows, selected=selected, model=model)


def training_rows(data: TrainingData, candidates: dict[str, object], k: int = NDCG_K) -> tuple[CVRow, ...]:
    """Fit each candidate on all the data and score it on the same data.

    For too few scenes to hold one out: the rows say how well each ranker fits the
    labels (``n_folds`` = 0 marks a training-set row), not how it generalises.
    """
    rows = []
    names = list(data.feature_names)
    for name, estimator in candidates.items():
        start = time.perf_counter()
        fitted = clone_estimator(estimator).fit(data.X, data.y, data.groups, feature_names=names)
        seconds = time.perf_counter() - start
        scores = fitted.decision_function(data.X)
        per_group = ndcg_per_group(data.y, scores, data.groups, k)
        scored = per_group[np.isfinite(per_group)]
        rows.append(
            CVRow(
                ranker=name,
                ndcg_mean=float(scored.mean()) if scored.size else float("nan"),
                ndcg_std=float(scored.std()) if scored.size else float("nan"),
                top1_precision=top1_precision(data.y, scores, data.groups),
                fit_seconds=seconds,
                n_folds=0,
                n_scored=int(scored.size),
                k=k,
            )
        )
    return tuple(rows)


def clone_estimator(estimator: object) -> object:
    """An unfitted copy with the same parameters (scikit-learn's clone)."""
    return clone(estimator)
