"""Grouped k-fold comparison: folds of whole scenes, rows equal to folds fitted by hand."""

from __future__ import annotations

import numpy as np
import pytest

from core.ranking.cv import leave_one_scene_out
from core.ranking.group_cv import fold_of_groups, group_kfold_rows
from core.ranking.metrics import ndcg_at_k
from core.ranking.pointwise import PointwiseRanker


def test_every_scene_is_in_exactly_one_fold_and_folds_are_balanced():
    groups = np.repeat(np.array(["s3", "s1", "s0", "s2", "s4", "s6", "s5"]), 3)
    folds = fold_of_groups(groups, 3)
    for g in np.unique(groups):
        assert np.unique(folds[groups == g]).size == 1  # a scene never splits
    per_fold = [np.unique(groups[folds == f]).size for f in range(3)]
    assert sorted(per_fold) == [2, 2, 3]
    with pytest.raises(ValueError, match="n_folds"):
        fold_of_groups(groups, 1)


def test_rows_match_folds_fitted_by_hand(small_data):
    keep = small_data.groups < 6
    X, y, groups = small_data.X[keep], small_data.y[keep], small_data.groups[keep]
    [row] = group_kfold_rows({"pointwise": PointwiseRanker()}, X, y, groups, n_folds=3, k=10)
    folds = np.unique(groups, return_inverse=True)[1] % 3
    scores = np.zeros(len(y))
    for f in range(3):
        model = PointwiseRanker().fit(X[folds != f], y[folds != f], groups[folds != f])
        scores[folds == f] = model.decision_function(X[folds == f])
    by_hand = [ndcg_at_k(y[groups == g], scores[groups == g], 10) for g in np.unique(groups)]
    assert row.n_folds == 3 and row.n_scored == 6
    assert row.ndcg_mean == pytest.approx(np.mean(by_hand))


def test_one_scene_per_fold_is_leave_one_scene_out(small_data):
    keep = small_data.groups < 4
    X, y, groups = small_data.X[keep], small_data.y[keep], small_data.groups[keep]
    [grouped] = group_kfold_rows({"p": PointwiseRanker()}, X, y, groups, n_folds=4)
    [loso] = leave_one_scene_out({"p": PointwiseRanker()}, X, y, groups)
    assert grouped.ndcg_mean == pytest.approx(loso.ndcg_mean)
    assert grouped.top1_precision == pytest.approx(loso.top1_precision)


def test_too_few_scenes_is_refused(small_data):
    keep = small_data.groups < 2
    with pytest.raises(ValueError, match="3 folds need at least 3 scenes"):
        group_kfold_rows({"p": PointwiseRanker()}, small_data.X[keep], small_data.y[keep], small_data.groups[keep], n_folds=3)
