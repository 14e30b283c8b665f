"""Which candidate to label next: the one the ranker is least sure of among its top picks.

The *suggested* order of the browser's "After a label" choice (issue 11 §4). NDCG@10
only counts the first ten places, and the first place is the grasp that gets executed,
so a label is worth most where the ranker's top of the list is undecided. Among the
``top_k`` best-scored unlabeled candidates, we suggest the one whose score is closest
to a rank neighbour's (the smallest *margin*): there the ranker cannot tell which of
two grasps goes first, and one label settles it. Ties go to the better-ranked one.

Why margin and not disagreement with the heuristic or the sim: margin needs nothing but
the ranker's own scores, so it works on any planner and on real scenes without a
simulator; ``benchmarks/bench_label_efficiency.py`` measures it against random order and
against "the top unlabeled" (greedy) on sim-labeled scenes.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

SUGGEST_TOP_K = 10  # NDCG@10's cut-off (seed 001 §3.5)
STRATEGIES = ("suggested", "greedy", "random")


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


def next_by_strategy(
    strategy: str,
    scores: npt.ArrayLike,
    labeled: npt.ArrayLike,
    eligible: npt.ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    top_k: int = SUGGEST_TOP_K,
) -> int | None:
    """The next candidate by ``suggested`` (:func:`suggest_next`), ``greedy`` (the best unlabeled) or ``random``."""
    if strategy == "suggested":
        return suggest_next(scores, labeled, eligible, top_k)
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
