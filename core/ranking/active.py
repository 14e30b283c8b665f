"""Which candidate to label next: one the ranker's top picks are unsure of.

The *suggested* order of the browser's "After a label" choice (issue 11 §4). NDCG@10
only counts the first ten places, and the first place is the grasp that gets executed,
so a label is worth most at the ranker's top of the list. Two ways to find the unsure
one among the ``top_k`` best-scored unlabeled candidates are here:

- :func:`most_disputed` (``disagree``, what the browser suggests): the one the
  planner's heuristic ranks most differently from the ranker. Before the first refit
  the ranker *is* the heuristic, so it is the best unlabeled one.
- :func:`suggest_next` (``suggested`` here, by margin): the one whose score is closest
  to a rank neighbour's.

``benchmarks/bench_label_efficiency.py`` measured them, a ``mixed`` order (disagreement
and random in turn), the best unlabeled (greedy) and random order on a dense sim-labeled
pool of the ``make model`` scenes (docs/label_efficiency.md): disagreement was at least
the margin rule's NDCG@10 from 40 labels on, so the browser uses it; no order beat random
order beyond its noise (disagreement is worse below 40 labels and level from 160).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

SUGGEST_TOP_K = 10  # NDCG@10's cut-off (seed 001 §3.5)
STRATEGIES = ("suggested", "disagree", "mixed", "greedy", "random")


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


def next_by_strategy(
    strategy: str,
    scores: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    top_k: int = SUGGEST_TOP_K,
    reference: npt.ArrayLike | None = None,
) -> int | None:
    """The next candidate by ``suggested`` (:func:`suggest_next`), ``disagree`` (:func:`most_disputed`
    against ``reference``), ``mixed`` (``disagree`` when the scene has an even number of labels,
    ``random`` when odd: half the labels explore), ``greedy`` (the best unlabeled) or ``random``."""
    if strategy == "mixed":
        strategy = "random" if int(np.count_nonzero(labeled)) % 2 else "disagree"
    if strategy == "suggested":
        return suggest_next(scores, labeled, eligible, top_k)
    if strategy == "disagree":
        if reference is None:
            raise ValueError("reference: the disagree strategy needs the reference scores")
        return most_disputed(scores, reference, labeled, eligible, top_k)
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
