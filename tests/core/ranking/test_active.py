"""Which candidate to label next: the k-center suggestion (hand cases, a loop oracle, properties), margins,
disagreement and the committee (hand cases and brute force), the strategy dispatch and refusals."""

from __future__ import annotations

import numpy as np
import pytest

from core.ranking.active import (
    committee_next,
    diverse_next,
    farthest_from_labeled,
    next_by_strategy,
    score_margins,
    standardised,
    suggest_next,
    suggestion_pool,
)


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


# The browser's "suggested": a k-center step on the scene's suggestion pool.


def test_standardised_columns_by_hand_and_constant_or_non_finite_columns_are_zero():
    X = np.array([[1.0, 5.0, 0.0], [3.0, 5.0, np.inf]])
    np.testing.assert_allclose(standardised(X), [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])


def test_pool_is_the_best_scored_and_seeded_draws_of_the_rest():
    scores = np.array([9.0, 1.0, 8.0, 2.0, 7.0, 3.0, np.nan])
    eligible = np.array([True, True, False, True, True, True, True])
    pool = suggestion_pool(scores, eligible, seed=4, top=2, spread=2)
    assert {0, 4} <= set(pool.tolist())  # the two best eligible (2 is not eligible)
    assert len(pool) == 4 and 2 not in pool and set(pool.tolist()) <= {0, 1, 3, 4, 5, 6}
    assert pool.tolist() == suggestion_pool(scores, eligible, seed=4, top=2, spread=2).tolist()  # seeded
    drawn = {tuple(suggestion_pool(scores, eligible, seed=s, top=2, spread=2).tolist()) for s in range(40)}
    assert {frozenset(d) - {0, 4} for d in drawn} == {frozenset(p) for p in
                                                       [(1, 3), (1, 5), (1, 6), (3, 5), (3, 6), (5, 6)]}
    assert suggestion_pool(scores, eligible, top=10, spread=10).tolist() == [0, 1, 3, 4, 5, 6]  # fewer: all


def test_farthest_from_labeled_by_hand_in_one_dimension():
    X = np.array([[0.0], [1.0], [5.0], [10.0]])
    labeled = np.array([True, False, False, False])
    assert farthest_from_labeled(X, labeled, [0, 1, 2, 3]) == 3  # 10 from 0
    labeled[3] = True
    assert farthest_from_labeled(X, labeled, [0, 1, 2, 3]) == 2  # nearest labeled: 1 -> 1, 2 -> 5
    assert farthest_from_labeled(X, labeled, [0, 1, 3]) == 1  # only the candidates given
    assert farthest_from_labeled(X, np.ones(4, dtype=bool), [0, 1, 2, 3]) is None


def test_farthest_from_labeled_measures_in_standardised_units():
    # x: [0, 2, 0, 1] (std 0.829), y: [0, 0, 1000, 0] (std 433.0). From the labeled candidate 0,
    # candidate 1 is (2 / 0.829)^2 = 5.82 away and candidate 2 (1000 / 433.0)^2 = 5.33 away:
    # 1 is the farthest, though in raw units 2 is 500 times farther.
    X = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1000.0], [1.0, 0.0]])
    assert farthest_from_labeled(X, np.array([True, False, False, False]), [0, 1, 2, 3]) == 1


def _farthest_oracle(X, labeled, candidates):
    """Loops, no shared code: standardise over candidates and labeled ones, max of min distance."""
    rows = sorted(set(candidates) | {i for i in range(len(X)) if labeled[i]})
    cols = []
    for f in range(X.shape[1]):
        values = [X[r, f] for r in rows]
        mean = sum(values) / len(values)
        std = (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5
        cols.append((mean, std))
    def z(i):
        return [(X[i, f] - m) / s if s >= 1e-12 else 0.0 for f, (m, s) in enumerate(cols)]
    best, best_d = None, -1.0
    for i in candidates:
        if labeled[i]:
            continue
        d = min(sum((a - b) ** 2 for a, b in zip(z(i), z(j))) for j in range(len(X)) if labeled[j])
        if d > best_d:
            best, best_d = i, d
    return best


def test_farthest_from_labeled_matches_a_loop_oracle():
    rng = np.random.default_rng(5)
    for _ in range(40):
        n, f = int(rng.integers(2, 20)), int(rng.integers(1, 5))
        X = rng.normal(size=(n, f)) * rng.uniform(0.1, 100, size=f)
        labeled = rng.random(n) < 0.3
        labeled[int(rng.integers(n))] = True
        candidates = sorted(rng.choice(n, size=int(rng.integers(1, n + 1)), replace=False).tolist())
        assert farthest_from_labeled(X, labeled, candidates) == _farthest_oracle(X, labeled, candidates)


def test_diverse_next_labels_every_eligible_candidate_once_and_is_seeded():
    rng = np.random.default_rng(1)
    X, scores = rng.normal(size=(30, 4)), rng.normal(size=30)
    eligible = rng.random(30) < 0.8
    for seed in (0, 1):
        labeled, picks = np.zeros(30, dtype=bool), []
        while (pick := diverse_next(X, scores, labeled, eligible, seed, top=8, spread=4)) is not None:
            assert eligible[pick] and not labeled[pick]
            labeled[pick] = True
            picks.append(pick)
        assert sorted(picks) == np.flatnonzero(eligible).tolist()  # the pool first, then the rest
        pool = set(suggestion_pool(scores, eligible, seed, top=8, spread=4).tolist())
        assert set(picks[:12]) == pool
    firsts = {diverse_next(X, scores, np.zeros(30, dtype=bool), eligible, seed, top=8, spread=4) for seed in range(60)}
    assert len(firsts) > 5  # the first pick of a scene is a seeded draw, not always the same candidate
    again = [diverse_next(X, scores, np.zeros(30, dtype=bool), eligible, 7) for _ in range(3)]
    assert len(set(again)) == 1


def test_diverse_next_ignores_the_units_and_offsets_of_features():
    rng = np.random.default_rng(2)
    X, scores = rng.normal(size=(25, 3)), rng.normal(size=25)
    rescaled = X * np.array([1000.0, 0.001, 1.0]) + np.array([5.0, -3.0, 100.0])
    labeled_a, labeled_b = np.zeros(25, dtype=bool), np.zeros(25, dtype=bool)
    for _ in range(10):
        a = diverse_next(X, scores, labeled_a, seed=3, top=10, spread=5)
        b = diverse_next(rescaled, scores, labeled_b, seed=3, top=10, spread=5)
        assert a == b
        labeled_a[a] = labeled_b[b] = True


def test_committee_takes_the_most_varying_rank_among_the_top():
    scores = np.array([5.0, 4.0, 3.0, 2.0, 1.0])
    labeled = np.zeros(5, dtype=bool)
    committee = [np.array([5.0, 4.0, 3.0, 2.0, 1.0]), np.array([4.0, 5.0, 3.0, 1.0, 2.0]),
                 np.array([1.0, 4.0, 3.0, 2.0, 5.0])]
    # rank places: 0 -> 0, 1, 4 (std 1.70); 1 -> 1, 0, 1; 2 -> 2, 2, 2; 4 -> 4, 3, 0 (std 1.70, not in the top 3)
    assert committee_next(committee, scores, labeled, top_k=3) == 0
    assert committee_next(committee, scores, labeled, top_k=5) == 0  # ties go to the better-ranked
    labeled[0] = True
    assert committee_next(committee, scores, labeled, top_k=3) == 1  # 1 varies (0.47), 2 and 3 do not
    assert committee_next([], scores, labeled) == 1  # no committee: the best unlabeled
    assert committee_next(committee, scores, np.ones(5, dtype=bool)) is None


def test_strategy_dispatch_and_refusals():
    X, scores = np.eye(4), np.array([4.0, 3.0, 2.0, 1.0])
    labeled = np.array([True, False, False, False])
    assert next_by_strategy("suggested", scores, labeled, features=X, seed=2) == diverse_next(X, scores, labeled, seed=2)
    assert next_by_strategy("margin", scores, labeled) == suggest_next(scores, labeled)
    assert next_by_strategy("committee", scores, labeled) == 1
    with pytest.raises(ValueError, match="features"):
        next_by_strategy("suggested", scores, labeled)
    with pytest.raises(ValueError, match="3 rows, expected 4"):
        diverse_next(X[:3], scores, labeled)
