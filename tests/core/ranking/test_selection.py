"""core.ranking.selection.select_ranker: the one routine behind the Train button and
`grasplab train` (issue 13 §7): when the table is held out, which row is saved, the note."""

from __future__ import annotations

import numpy as np
import pytest

from core.ranking.cv import leave_one_scene_out
from core.ranking.dataset import training_data_from_arrays
from core.ranking.selection import CV_MIN_SCENES, ranker_candidates, select_ranker


def data_of(small_data, n_groups: int):
    keep = small_data.groups < n_groups
    return training_data_from_arrays(
        {
            "X": small_data.X[keep], "y": small_data.y[keep], "groups": small_data.groups[keep],
            "keys": np.array([f"edge:{i}" for i in range(int(keep.sum()))]),
            "feature_names": np.array(small_data.feature_names),
        },
        "synthetic",
    )


RANKERS = ("ndcg", "pairwise", "pointwise")


def test_from_three_scenes_the_rows_are_leave_one_scene_out_and_the_best_is_saved(small_data) -> None:
    data = data_of(small_data, CV_MIN_SCENES)
    report = select_ranker(data, RANKERS)
    assert report.cross_validated and report.n_scenes == 3 and report.n_candidates == len(data.y)
    by_hand = leave_one_scene_out(
        ranker_candidates(data, RANKERS, (), 10), data.X, data.y, data.groups, list(data.feature_names), 10
    )
    assert [(r.ranker, r.ndcg_mean, r.top1_precision, r.n_folds) for r in report.rows] == [
        (r.ranker, r.ndcg_mean, r.top1_precision, r.n_folds) for r in by_hand
    ]
    best = max(report.rows, key=lambda r: (r.ndcg_mean, r.top1_precision)).ranker
    assert report.best == report.chosen == best
    assert report.note.startswith("leave-one-scene-out over 3 scenes")
    assert type(report.model).__name__ == {"ndcg": "NDCGRankSVM", "pairwise": "PairwiseRankSVM",
                                           "pointwise": "PointwiseRanker"}[best]
    assert report.model.training_summary_["n_groups"] == 3  # refitted on every scene


def test_below_three_scenes_the_rows_are_training_fit_and_say_so(small_data) -> None:
    report = select_ranker(data_of(small_data, 2), RANKERS)
    assert not report.cross_validated and report.best is None
    assert {r.n_folds for r in report.rows} == {0} and "train" in report.table()
    assert report.note.startswith("training fit only (fewer than 3 labeled scenes; 2 scenes)")
    assert report.chosen == "ndcg"  # the seed's ranker when nothing is held out


def test_the_user_picks_the_row_to_save_and_the_table_is_the_same(small_data) -> None:
    data = data_of(small_data, 4)
    default = select_ranker(data, RANKERS)
    picked = select_ranker(data, RANKERS, save="pointwise")
    assert picked.chosen == "pointwise" and type(picked.model).__name__ == "PointwiseRanker"
    assert picked.best == default.best
    assert [(r.ranker, r.ndcg_mean) for r in picked.rows] == [(r.ranker, r.ndcg_mean) for r in default.rows]
    with pytest.raises(ValueError, match=r"save: expected one of the compared rankers \['ndcg', 'pairwise', 'pointwise'\]"):
        select_ranker(data, RANKERS, save="heuristic")


def test_cv_can_be_forced_either_way(small_data) -> None:
    assert select_ranker(data_of(small_data, 2), ("pointwise",), cv="loso").cross_validated
    forced = select_ranker(data_of(small_data, 4), ("pointwise",), cv="none")
    assert not forced.cross_validated and forced.note.startswith("training fit only (--cv none")
    assert forced.as_dict()["chosen"] == "pointwise" and "model" not in forced.as_dict()
