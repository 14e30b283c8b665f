"""Suggested next label: margins by brute force, the top-k window, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from core.ranking.active import next_by_strategy, score_margins, suggest_next


def test_margins_equal_the_nearest_other_score_by_brute_force():
    rng = np.random.default_rng(0)
    scores = rng.normal(size=25)
    brute = [min(abs(scores[i] - scores[j]) for j in range(25) if j != i) for i in range(25)]
    np.testing.assert_allclose(score_margins(scores), brute)
    assert score_margins([1.0]).tolist() == [np.inf]


def test_suggests_the_closest_call_among_the_top_unlabeled():
    scores = np.array([10.0, 9.0, 8.95, 5.0, 4.999, 1.0])
    labeled = np.zeros(6, dtype=bool)
    assert suggest_next(scores, labeled, top_k=3) == 1  # 9.0 vs 8.95: the closest call in the top 3
    assert suggest_next(scores, labeled, top_k=6) == 3  # 5.0 vs 4.999 once the window reaches them
    labeled[[1, 2]] = True  # a labeled neighbour still defines the margin
    assert suggest_next(scores, labeled, top_k=2) == 3
    assert suggest_next(scores, np.ones(6, dtype=bool)) is None


def test_ineligible_candidates_are_neither_suggested_nor_neighbours():
    scores = np.array([10.0, 9.99, 9.0, 8.0])
    eligible = np.array([True, False, True, True])
    # Without candidate 1, candidate 0's nearest score is 9.0 (margin 1), the same as 2's and 3's.
    assert suggest_next(scores, np.zeros(4, dtype=bool), eligible, top_k=3) == 0
    assert suggest_next(scores, np.zeros(4, dtype=bool), eligible, top_k=3) != 1


def test_greedy_and_random_and_bad_input():
    scores = np.array([1.0, 3.0, 2.0])
    labeled = np.array([False, True, False])
    assert next_by_strategy("greedy", scores, labeled) == 2
    picks = {next_by_strategy("random", scores, labeled, rng=np.random.default_rng(s)) for s in range(20)}
    assert picks == {0, 2}
    with pytest.raises(ValueError, match="strategy"):
        next_by_strategy("best", scores, labeled)
    with pytest.raises(ValueError, match=r"expected \(N,\)"):
        suggest_next(scores, labeled[:2])
    assert suggest_next([np.nan, 1.0], [False, False], top_k=1) == 1  # NaN ranks last


def test_most_disputed_matches_a_brute_force_oracle():
    from core.ranking.active import most_disputed

    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(1, 30))
        scores, reference = rng.normal(size=n).round(1), rng.normal(size=n).round(1)
        labeled, eligible = rng.random(n) < 0.3, rng.random(n) < 0.8
        pool = [i for i in range(n) if eligible[i]]

        def place(values, i, pool=pool):  # stable descending rank among the pool
            return sum(values[j] > values[i] or (values[j] == values[i] and j < i) for j in pool)

        open_ = sorted((i for i in pool if not labeled[i]), key=lambda i: place(scores, i))[:10]
        expected = None
        for i in open_:  # the first (best-ranked) of the largest disagreement
            if expected is None or abs(place(scores, i) - place(reference, i)) > abs(
                place(scores, expected) - place(reference, expected)
            ):
                expected = i
        assert most_disputed(scores, reference, labeled, eligible) == expected


def test_mixed_alternates_disagree_and_random_by_the_scene_label_count():
    from core.ranking.active import most_disputed

    scores = np.array([5.0, 4.0, 3.0, 2.0, 1.0])
    reference = np.array([1.0, 2.0, 3.0, 4.0, 5.0])  # the reverse: candidate 0 is the most disputed
    even = np.array([False, False, False, True, True])  # two labels: disagree's turn
    assert next_by_strategy("mixed", scores, even, reference=reference) == most_disputed(scores, reference, even) == 0
    odd = np.array([False, False, False, False, True])  # one label: random's turn, among the unlabeled
    picks = {next_by_strategy("mixed", scores, odd, rng=np.random.default_rng(s), reference=reference) for s in range(40)}
    assert picks == {0, 1, 2, 3}
