"""Leave-one-scene-out evaluation of rankers, side by side, as a table of rows.

For each ranker and each scene, a fresh clone is fitted on all the other scenes and
scores the held-out one. A row reports, over the folds:

- ``ndcg_mean`` / ``ndcg_std``: NDCG@k of the held-out scene. A held-out scene whose
  labels are all 0 has no NDCG (see :mod:`core.ranking.metrics`) and is left out of
  these two (``n_scored`` counts the folds that remain).
- ``top1_precision``: the fraction of held-out scenes whose top-scored candidate is
  labeled 2 (every fold counts).
- ``fit_seconds``: the mean fit time per fold (wall clock; for comparison within a run).

A fold whose training scenes cannot be fitted (e.g. no other scene has two different
labels) is an error: the message names the held-out scene.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt
from sklearn.base import clone

from core.ranking.metrics import NDCG_K, ndcg_per_group, top1_precision
from core.ranking.validation import check_ranking_data

MIN_CV_GROUPS = 2  # leave-one-out needs a scene to train on besides the held-out one


@dataclass(frozen=True)
class CVRow:
    """One ranker's leave-one-scene-out result.

    Attributes:
        ranker: the name it was given.
        ndcg_mean, ndcg_std: NDCG@k over the scored folds (NaN if none).
        top1_precision: fraction of folds whose top candidate is labeled 2.
        fit_seconds: mean fit time per fold, s.
        n_folds: folds run (= scenes).
        n_scored: folds with a label above 0 in the held-out scene.
        k: the cut-off.
    """

    ranker: str
    ndcg_mean: float
    ndcg_std: float
    top1_precision: float
    fit_seconds: float
    n_folds: int
    n_scored: int
    k: int

    def as_dict(self) -> dict[str, object]:
        """The row as a JSON-ready dict (NaN becomes None)."""
        return {
            key: (None if isinstance(value, float) and np.isnan(value) else value)
            for key, value in asdict(self).items()
        }


def leave_one_scene_out(
    rankers: Mapping[str, object],
    X: npt.ArrayLike,
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    feature_names: Sequence[str] | None = None,
    k: int = NDCG_K,
) -> list[CVRow]:
    """Evaluate each ranker by leave-one-scene-out cross-validation.

    Args:
        rankers: name -> unfitted estimator (cloned per fold; it is not modified).
        X: (N, F) features.
        y: (N,) labels in {0, 1, 2}.
        groups: (N,) scene id per row; at least 2 scenes.
        feature_names: (F,) names, passed to each fit.
        k: the NDCG cut-off of the evaluation.
    Returns:
        one row per ranker, in the mapping's order.
    """
    data = check_ranking_data(X, y, groups, feature_names)
    if data.n_groups < MIN_CV_GROUPS:
        raise ValueError(
            f"groups: leave-one-scene-out needs at least {MIN_CV_GROUPS} scenes, got {data.n_groups}"
        )
    group_rows = data.group_rows()
    rows = []
    for name, ranker in rankers.items():
        ndcgs, top1s, seconds = [], [], []
        for g, held_out in enumerate(group_rows):
            train = np.ones(len(data.y), dtype=bool)
            train[held_out] = False
            model = clone(ranker)
            started = time.perf_counter()
            try:
                model.fit(
                    data.X[train],
                    data.y[train],
                    data.group_index[train],
                    feature_names=feature_names,
                )
            except ValueError as exc:
                raise ValueError(
                    f"{name}: fold holding out scene {data.group_names[g].item()!r}: {exc}"
                ) from exc
            seconds.append(time.perf_counter() - started)
            scores = model.decision_function(data.X[held_out])
            y_held = data.y[held_out]
            fold = np.zeros(len(held_out))
            ndcgs.append(float(ndcg_per_group(y_held, scores, fold, k=k)[0]))
            top1s.append(top1_precision(y_held, scores, fold))
        scored = np.asarray([v for v in ndcgs if not np.isnan(v)])
        rows.append(
            CVRow(
                ranker=name,
                ndcg_mean=float(scored.mean()) if len(scored) else float("nan"),
                ndcg_std=float(scored.std()) if len(scored) else float("nan"),
                top1_precision=float(np.mean(top1s)),
                fit_seconds=float(np.mean(seconds)),
                n_folds=len(group_rows),
                n_scored=len(scored),
                k=int(k),
            )
        )
    return rows


def format_cv_table(rows: Sequence[CVRow]) -> str:
    """A fixed-width text table of the rows, one ranker per line (folds "train": a training-fit row)."""
    k = rows[0].k if rows else NDCG_K
    header = f"{'ranker':<12} {f'NDCG@{k} (mean ± std)':>22} {'top-1 prec.':>11} {'fit s/fold':>10} {'folds':>7}"
    lines = [header, "-" * len(header)]
    for row in rows:
        ndcg = f"{row.ndcg_mean:.3f} ± {row.ndcg_std:.3f}"
        folds = f"{row.n_scored}/{row.n_folds}" if row.n_folds else "train"  # n_folds 0: a training-fit row
        lines.append(
            f"{row.ranker:<12} {ndcg:>22} {row.top1_precision:>11.3f} {row.fit_seconds:>10.3f} {folds:>7}"
        )
    return "\n".join(lines)
