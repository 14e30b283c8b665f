""""After a label: suggested": among the top unlabeled, shown, prefilter-OK candidates, the one the
planner's heuristic ranks most differently from the ranker."""

from __future__ import annotations

import dataclasses

import numpy as np

from app.state import ADVANCE_MODES, ClientState, compute_mask, suggested_target
from tests.app.test_view_model import make_grasps

# make_grasps: scores [0.5, 2.0, -1.0, 2.0, 0.0, 1.0], prefilter [0, 0, 1, 3, 0, 2]; eligible 0, 1, 4.
QUALITY = np.array([0.0, 1.0, 5.0, 5.0, 2.0, 5.0])  # the heuristic's opinion; 2, 3, 5 are marked


def _state(labels: list[int], mask: list[bool] | None = None, quality=QUALITY) -> ClientState:
    grasps = dataclasses.replace(make_grasps(), quality=np.asarray(quality, dtype=np.float64))
    state = ClientState(grasps=grasps, labels=np.array(labels, dtype=np.int64))
    state.mask = np.array(mask, dtype=bool) if mask is not None else compute_mask(state)
    return state


def test_suggested_is_offered_after_a_label() -> None:
    assert "suggested" in ADVANCE_MODES


def test_suggested_takes_the_most_disputed_among_prefilter_ok() -> None:
    # Ranker places among the eligible: 1 -> 0, 0 -> 1, 4 -> 2; heuristic: 4 -> 0, 1 -> 1, 0 -> 2.
    # Disagreement: 1 -> 1, 0 -> 1, 4 -> 2: candidate 4.
    assert suggested_target(_state([-1] * 6)) == 4
    # 4 labeled: 1 and 0 tie at 1; the better ranked, 1.
    assert suggested_target(_state([-1, -1, -1, -1, 2, -1])) == 1
    # The heuristic agreeing everywhere: the ranker's best unlabeled.
    scores = make_grasps().scores
    assert suggested_target(_state([-1] * 6, quality=scores)) == 1
    assert suggested_target(_state([1, 2, -1, -1, 0, -1])) is None  # every eligible one labeled
    assert suggested_target(ClientState()) is None


def test_suggested_follows_the_live_scores_and_the_filters() -> None:
    live = np.array([3.0, 0.0, 9.0, 9.0, 2.9, 9.0])  # 2, 3, 5 are marked: never suggested
    # Live places: 0 -> 0, 4 -> 1, 1 -> 2; heuristic 4 -> 0, 1 -> 1, 0 -> 2: 0 disagrees by 2.
    assert suggested_target(_state([-1] * 6), live) == 0
    hidden_0 = [False, True, True, True, True, True]
    # Without 0 the two agree (4 then 1): the live ranker's best, 4.
    assert suggested_target(_state([-1] * 6, hidden_0), live) == 4
