"""Which candidate to label next: the browser's "After a label: suggested" (issue 11 §4).

:func:`diverse_next` (``suggested``, what the browser suggests) spreads one scene's labels
over the candidates' feature space. It is a k-center greedy step on the scene's
*suggestion pool* (:func:`suggestion_pool`: the ranker's ``POOL_TOP`` best eligible
candidates and ``POOL_SPREAD`` seeded draws of the others), with the features
standardised over that pool. The first label of a scene is a seeded draw from the pool.
Each later one is the pool's unlabeled candidate farthest from its nearest labeled one.

Why: NDCGRankSVM learns only from label differences *within* a scene. Ten labels spread
over the scene's candidates carry more such differences than ten near-duplicates from the
top of the ranking, and they cover the feature directions a linear ranker must weigh.

The other orders are kept for the benchmark:

- :func:`most_disputed` (``disagree``, the browser's previous rule): among the ranker's top
  ``top_k`` unlabeled, the one the planner's heuristic ranks most differently;
- :func:`suggest_next` (``margin``): among the top ``top_k``, the closest score to a rank
  neighbour's;
- :func:`committee_next` (``committee``): among the top ``top_k``, the one whose rank
  varies most over a committee of rankers fitted on bootstrap resamples of the labeled scenes;
- ``mixed`` (disagree and random in turn), ``greedy`` (the best unlabeled), ``random``.

``benchmarks/bench_label_efficiency.py`` measures them on a dense sim-labeled pool of the
``make model`` scenes (docs/label_efficiency.md). The order was chosen on the validation
split only and reported on the other split.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.ranking.base import MIN_FEATURE_SCALE

SUGGEST_TOP_K = 10  # NDCG@10's cut-off (seed 001 §3.5)
POOL_TOP = 45  # the suggestion pool: the ranker's best eligible candidates ...
POOL_SPREAD = 15  # ... and seeded draws of the others; the benchmark pool's make-up (docs/label_efficiency.md)
STRATEGIES = ("suggested", "disagree", "margin", "committee", "mixed", "greedy", "random")


def score_margins(scores: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(N,) distance of each score to the nearest other score (inf for a single candidate).

    In rank order this is min(s_prev − s_i, s_i − s_next): how close candidate i is
    to swapping places with a neighbour.
    """
    scores = np.asarray(scores, dtype=np.float64)
    n = scores.shape[0]
    margins = np.full(n, np.inf)
    if n < 2:
        return margins
    order = np.argsort(-scores, kind="stable")
    ranked = scores[order]
    gaps = ranked[:-1] - ranked[1:]  # >= 0
    ranked_margin = np.full(n, np.inf)
    ranked_margin[:-1] = gaps
    ranked_margin[1:] = np.minimum(ranked_margin[1:], gaps)
    margins[order] = ranked_margin
    return margins


def suggest_next(
    scores: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    top_k: int = SUGGEST_TOP_K,
) -> int | None:
    """Index of the candidate to label next, or None when every eligible one is labeled.

    Args:
        scores: (N,) the current ranker's scores (NaN = unscored, ranked last).
        labeled: (N,) bool, already labeled.
        eligible: (N,) bool, may be suggested (e.g. shown and prefilter-OK); None = all.
        top_k: how many of the best unlabeled candidates are considered.

    Returns:
        Among the ``top_k`` best-scored eligible unlabeled candidates, the one with the
        smallest margin to its neighbours in the ranking of all eligible candidates.
    """
    scores = np.nan_to_num(np.asarray(scores, dtype=np.float64), nan=-np.inf)
    labeled = np.asarray(labeled, dtype=bool)
    eligible = np.ones(scores.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    if scores.ndim != 1 or labeled.shape != scores.shape or eligible.shape != scores.shape:
        raise ValueError(f"suggest_next: expected (N,) scores, labeled and eligible, got {scores.shape}, "
                         f"{labeled.shape}, {eligible.shape}")
    if top_k < 1:
        raise ValueError(f"top_k: expected at least 1, got {top_k}")
    pool = np.flatnonzero(eligible)
    margins = np.full(scores.shape[0], np.inf)
    margins[pool] = score_margins(scores[pool])
    candidates = pool[~labeled[pool]]
    if candidates.size == 0:
        return None
    best_first = candidates[np.argsort(-scores[candidates], kind="stable")][:top_k]
    return int(best_first[np.argmin(margins[best_first])])  # argmin takes the first (best-ranked) tie


def rank_positions(scores: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """(N,) each candidate's place in the descending order of ``scores`` (0 = best; NaN last, ties stable)."""
    scores = np.nan_to_num(np.asarray(scores, dtype=np.float64), nan=-np.inf)
    positions = np.empty(scores.shape[0], dtype=np.int64)
    positions[np.argsort(-scores, kind="stable")] = np.arange(scores.shape[0])
    return positions


def most_disputed(
    scores: npt.ArrayLike,
    reference: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    top_k: int = SUGGEST_TOP_K,
) -> int | None:
    """Among the ``top_k`` best unlabeled by ``scores``, the one ``reference`` ranks most differently.

    The rank places are taken among the eligible candidates; ties of the disagreement go
    to the better-ranked one (so with ``reference == scores`` this is the best unlabeled).

    Args:
        scores: (N,) the ranker's scores.
        reference: (N,) another opinion (the planner's heuristic score).
        labeled: (N,) bool, already labeled.
        eligible: (N,) bool, may be suggested; None = all.
        top_k: how many of the best unlabeled are considered.
    """
    scores = np.asarray(scores, dtype=np.float64)
    reference = np.asarray(reference, dtype=np.float64)
    labeled = np.asarray(labeled, dtype=bool)
    eligible = np.ones(scores.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    if reference.shape != scores.shape or labeled.shape != scores.shape or eligible.shape != scores.shape:
        raise ValueError(f"most_disputed: expected (N,) arrays, got {scores.shape}, {reference.shape}, "
                         f"{labeled.shape}, {eligible.shape}")
    pool = np.flatnonzero(eligible)
    own, other = rank_positions(scores[pool]), rank_positions(reference[pool])
    open_ = np.flatnonzero(~labeled[pool])
    if open_.size == 0:
        return None
    best_first = open_[np.argsort(own[open_], kind="stable")][:top_k]
    gap = np.abs(own[best_first] - other[best_first])
    return int(pool[best_first[np.argmax(gap)]])  # argmax takes the first (best-ranked) tie


def _check_scene_arrays(name: str, n: int, **arrays: np.ndarray) -> None:
    for field, array in arrays.items():
        if array.shape[0] != n:
            raise ValueError(f"{name}: {field} has {array.shape[0]} rows, expected {n} (one per candidate)")


def suggestion_pool(
    scores: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    seed: int = 0,
    top: int = POOL_TOP,
    spread: int = POOL_SPREAD,
) -> npt.NDArray[np.int64]:
    """The candidates :func:`diverse_next` chooses among: the ``top`` best-scored eligible ones and
    ``spread`` seeded uniform draws of the other eligible ones (all of them when fewer).

    Args:
        scores: (N,) the ranker's scores (NaN ranks last).
        eligible: (N,) bool, may be suggested; None = all.
        seed: the draws' seed.
        top, spread: how many best-scored and drawn candidates.

    Returns:
        (M,) sorted candidate indices, M = min(top + spread, number eligible).
    """
    scores = np.nan_to_num(np.asarray(scores, dtype=np.float64), nan=-np.inf)
    eligible = np.ones(scores.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    _check_scene_arrays("suggestion_pool", scores.shape[0], eligible=eligible)
    if top < 0 or spread < 0:
        raise ValueError(f"suggestion_pool: top and spread must be >= 0, got {top}, {spread}")
    pool = np.flatnonzero(eligible)
    best_first = pool[np.argsort(-scores[pool], kind="stable")]
    rest = best_first[top:]
    drawn = np.random.default_rng(seed).choice(rest, size=min(spread, rest.size), replace=False)
    return np.sort(np.concatenate([best_first[:top], drawn])).astype(np.int64)


def standardised(features: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(n, F) each column minus its mean over the rows, over its standard deviation. A column whose
    deviation is below ``MIN_FEATURE_SCALE`` (a constant feature tells no candidate apart) or that
    holds a non-finite value is 0."""
    X = np.asarray(features, dtype=np.float64)
    Z = np.zeros_like(X)
    finite = np.isfinite(X).all(axis=0)
    scale = np.where(finite, np.nan_to_num(X, nan=0.0, posinf=0.0, neginf=0.0).std(axis=0), 0.0)
    varies = scale >= MIN_FEATURE_SCALE
    Z[:, varies] = (X[:, varies] - X[:, varies].mean(axis=0)) / scale[varies]
    return Z


def farthest_from_labeled(
    features: npt.ArrayLike, labeled: npt.ArrayLike, candidates: npt.ArrayLike, seed: int = 0,
) -> int | None:
    """One k-center greedy step: the unlabeled candidate whose nearest labeled one is farthest.

    Args:
        features: (N, F) the scene's features (raw: standardised here over ``candidates`` and
            the labeled ones).
        labeled: (N,) bool, already labeled.
        candidates: (M,) indices that may be returned.
        seed: with no labeled candidate, a seeded uniform draw of the unlabeled ``candidates``.

    Returns:
        The candidate index (the first in ``candidates`` order of equally far ones), or None when
        every one of ``candidates`` is labeled.
    """
    X = np.asarray(features, dtype=np.float64)
    labeled = np.asarray(labeled, dtype=bool)
    candidates = np.asarray(candidates, dtype=np.int64)
    if X.ndim != 2:
        raise ValueError(f"farthest_from_labeled: features must be (N, F), got shape {X.shape}")
    _check_scene_arrays("farthest_from_labeled", X.shape[0], labeled=labeled)
    open_ = candidates[~labeled[candidates]]
    if open_.size == 0:
        return None
    centres = np.flatnonzero(labeled)
    if centres.size == 0:
        return int(np.random.default_rng(seed).choice(open_))
    rows = np.union1d(candidates, centres)
    Z = standardised(X[rows])
    Z_open, Z_centres = Z[np.searchsorted(rows, open_)], Z[np.searchsorted(rows, centres)]
    nearest = np.min(((Z_open[:, None, :] - Z_centres[None, :, :]) ** 2).sum(axis=2), axis=1)
    return int(open_[np.argmax(nearest)])


def diverse_next(
    features: npt.ArrayLike,
    scores: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    seed: int = 0,
    top: int = POOL_TOP,
    spread: int = POOL_SPREAD,
) -> int | None:
    """The browser's *suggested* next candidate: :func:`farthest_from_labeled` on the scene's
    :func:`suggestion_pool`, measured from every eligible labeled candidate.

    Args:
        features: (N, F) the scene's candidates' features.
        scores: (N,) the current ranker's scores (they choose the pool's best part).
        labeled: (N,) bool, already labeled.
        eligible: (N,) bool, may be suggested (e.g. shown and prefilter-OK); None = all.
        seed: the pool's draws and the scene's first pick.
        top, spread: the pool's make-up (:func:`suggestion_pool`).

    Returns:
        A candidate index; when the pool is all labeled, the same step on every eligible
        candidate; None when every eligible candidate is labeled.
    """
    labeled = np.asarray(labeled, dtype=bool)
    eligible = np.ones(labeled.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    _check_scene_arrays("diverse_next", labeled.shape[0], eligible=eligible, scores=np.asarray(scores),
                        features=np.asarray(features))
    pool = suggestion_pool(scores, eligible, seed, top, spread)
    pick = farthest_from_labeled(features, labeled & eligible, pool, seed)
    if pick is None:  # the pool is all labeled: the rest of the eligible ones
        pick = farthest_from_labeled(features, labeled & eligible, np.flatnonzero(eligible), seed)
    return pick


def committee_next(
    committee: Sequence[npt.ArrayLike],
    scores: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    top_k: int = SUGGEST_TOP_K,
) -> int | None:
    """Query by committee: among the ``top_k`` best unlabeled by ``scores``, the one whose rank place
    (among the eligible) varies most over the ``committee``'s rankings (standard deviation; ties to
    the better-ranked). An empty committee gives the best unlabeled.

    Args:
        committee: C arrays (N,) of scores, e.g. rankers fitted on bootstrap resamples of the labeled scenes.
        scores: (N,) the current ranker's scores.
        labeled: (N,) bool, already labeled.
        eligible: (N,) bool, may be suggested; None = all.
        top_k: how many of the best unlabeled are considered.
    """
    scores = np.asarray(scores, dtype=np.float64)
    labeled = np.asarray(labeled, dtype=bool)
    eligible = np.ones(scores.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    members = [np.asarray(c, dtype=np.float64) for c in committee]
    _check_scene_arrays("committee_next", scores.shape[0], labeled=labeled, eligible=eligible,
                        **{f"committee[{i}]": c for i, c in enumerate(members)})
    pool = np.flatnonzero(eligible)
    open_ = np.flatnonzero(~labeled[pool])
    if open_.size == 0:
        return None
    best_first = open_[np.argsort(rank_positions(scores[pool])[open_], kind="stable")][:top_k]
    if not members:
        return int(pool[best_first[0]])
    places = np.stack([rank_positions(c[pool]) for c in members])  # (C, |pool|)
    return int(pool[best_first[np.argmax(places[:, best_first].std(axis=0))]])


def next_by_strategy(
    strategy: str,
    scores: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    top_k: int = SUGGEST_TOP_K,
    reference: npt.ArrayLike | None = None,
    features: npt.ArrayLike | None = None,
    seed: int = 0,
    committee: Sequence[npt.ArrayLike] = (),
) -> int | None:
    """The next candidate by ``suggested`` (:func:`diverse_next` on ``features``, with ``seed``),
    ``disagree`` (:func:`most_disputed` against ``reference``), ``margin`` (:func:`suggest_next`),
    ``committee`` (:func:`committee_next`), ``mixed`` (``disagree`` when the scene has an even number
    of labels, ``random`` when odd), ``greedy`` (the best unlabeled) or ``random`` (from ``rng``)."""
    if strategy == "mixed":
        strategy = "random" if int(np.count_nonzero(labeled)) % 2 else "disagree"
    if strategy == "suggested":
        if features is None:
            raise ValueError("features: the suggested strategy needs the candidates' features")
        return diverse_next(features, scores, labeled, eligible, seed)
    if strategy == "margin":
        return suggest_next(scores, labeled, eligible, top_k)
    if strategy == "disagree":
        if reference is None:
            raise ValueError("reference: the disagree strategy needs the reference scores")
        return most_disputed(scores, reference, labeled, eligible, top_k)
    if strategy == "committee":
        return committee_next(committee, scores, labeled, eligible, top_k)
    if strategy == "greedy":
        return suggest_next(scores, labeled, eligible, top_k=1)
    if strategy == "random":
        labeled = np.asarray(labeled, dtype=bool)
        mask = ~labeled if eligible is None else (np.asarray(eligible, dtype=bool) & ~labeled)
        pool = np.flatnonzero(mask)
        if pool.size == 0:
            return None
        return int((rng or np.random.default_rng(0)).choice(pool))
    raise ValueError(f"strategy: expected one of {STRATEGIES}, got {strategy!r}")
