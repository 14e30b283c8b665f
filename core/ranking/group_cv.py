"""Grouped k-fold comparison of rankers: whole scenes held out, a few folds instead of one per scene.

Leave-one-scene-out (:mod:`core.ranking.cv`) fits once per scene and ranker; the
default-model pipeline compares six rankers in every round over 60 scenes, so it holds
out ``n_folds`` interleaved blocks of scenes instead (scene ``g`` in sorted order goes to
fold ``g mod n_folds``: deterministic, no randomness). Per fold, a fresh clone is
fitted on the other folds and scores the held-out scenes; the row reports the held-out
scenes' mean NDCG@k (scenes with all labels 0 have none and are left out) and top-1
precision (every held-out scene counts). A fold whose other folds hold nothing to rank
(no scene with two different labels) scores its scenes all tied (0), as a ranker that
knows nothing would.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt
from sklearn.base import clone

from core.ranking.cv import CVRow
from core.ranking.metrics import NDCG_K, ndcg_per_group, top1_precision


def fold_of_groups(groups: npt.ArrayLike, n_folds: int) -> npt.NDArray[np.intp]:
    """(N,) fold index of each row: its group's position in sorted group order, mod ``n_folds``."""
    if n_folds < 2:
        raise ValueError(f"n_folds: expected at least 2, got {n_folds}")
    _, inverse = np.unique(np.asarray(groups), return_inverse=True)
    return (inverse.reshape(-1) % n_folds).astype(np.intp)


def group_kfold_rows(
    rankers: Mapping[str, object],
    X: npt.ArrayLike,
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    feature_names: Sequence[str] | None = None,
    n_folds: int = 5,
    k: int = NDCG_K,
) -> list[CVRow]:
    """One row per ranker: held-out NDCG@k and top-1 precision over grouped folds.

    Args:
        rankers: name -> unfitted estimator (cloned per fold).
        X: (N, F) features.
        y: (N,) labels in {0, 1, 2}.
        groups: (N,) scene id of each row; at least ``n_folds`` scenes.
        feature_names: (F,) names passed to each fit.
        n_folds: folds of whole scenes.
        k: NDCG cut-off.
    """
    X = np.asarray(X)
    y = np.asarray(y)
    groups = np.asarray(groups)
    if np.unique(groups).size < n_folds:
        raise ValueError(f"groups: {n_folds} folds need at least {n_folds} scenes, got {np.unique(groups).size}")
    folds = fold_of_groups(groups, n_folds)
    rows = []
    for name, ranker in rankers.items():
        scores = np.zeros(len(y), dtype=np.float64)
        for fold in range(n_folds):
            train, test = folds != fold, folds == fold
            try:
                fitted = clone(ranker).fit(X[train], y[train], groups[train], feature_names=feature_names)  # type: ignore[attr-defined]
            except ValueError:  # nothing to learn from the other folds: the ranker knows nothing
                continue  # its held-out scores stay 0 (all tied), which the metrics average over
            scores[test] = fitted.decision_function(X[test])
        per_group = ndcg_per_group(y, scores, groups, k)
        scored = per_group[np.isfinite(per_group)]
        rows.append(
            CVRow(
                ranker=name,
                ndcg_mean=float(scored.mean()) if scored.size else float("nan"),
                ndcg_std=float(scored.std()) if scored.size else float("nan"),
                top1_precision=top1_precision(y, scores, groups),
                fit_seconds=float("nan"),
                n_folds=n_folds,
                n_scored=int(scored.size),
                k=k,
            )
        )
    return rows
