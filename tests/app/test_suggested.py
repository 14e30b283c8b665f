""""After a label: suggested": the closest call among the top unlabeled, shown, prefilter-OK candidates."""

from __future__ import annotations

import numpy as np

from app.state import ADVANCE_MODES, ClientState, compute_mask, suggested_target
from tests.app.test_view_model import make_grasps


def _state(labels: list[int], mask: list[bool] | None = None) -> ClientState:
    # make_grasps: scores [0.5, 2.0, -1.0, 2.0, 0.0, 1.0], prefilter [0, 0, 1, 3, 0, 2]
    state = ClientState(grasps=make_grasps(), labels=np.array(labels, dtype=np.int64))
    state.mask = np.array(mask, dtype=bool) if mask is not None else compute_mask(state)
    return state


def test_suggested_is_offered_after_a_label() -> None:
    assert "suggested" in ADVANCE_MODES


def test_suggested_takes_the_smallest_margin_among_prefilter_ok() -> None:
    # Eligible (prefilter OK): 0 (0.5), 1 (2.0), 4 (0.0). Ranked 1, 0, 4; gaps 1.5, 0.5.
    # Margins: 1 -> 1.5, 0 -> 0.5, 4 -> 0.5; the tie goes to the better ranked, 0.
    assert suggested_target(_state([-1] * 6)) == 0
    # 0 labeled: it still counts for the margins, so 4 (0.5) beats 1 (1.5).
    assert suggested_target(_state([1, -1, -1, -1, -1, -1])) == 4
    assert suggested_target(_state([1, 2, -1, -1, 0, -1])) is None  # every eligible one labeled
    assert suggested_target(ClientState()) is None


def test_suggested_follows_the_live_scores_and_the_filters() -> None:
    live = np.array([3.0, 0.0, 9.0, 9.0, 2.9, 9.0])  # 2, 3, 5 are marked: never suggested
    # Eligible 0 (3.0), 4 (2.9), 1 (0.0): margins 0.1, 0.1, 2.9 -> 0 (better ranked of the tie).
    assert suggested_target(_state([-1] * 6), live) == 0
    hidden_0 = [False, True, True, True, True, True]
    # Without 0: 4 (2.9) and 1 (0.0) are 2.9 apart; the better ranked, 4.
    assert suggested_target(_state([-1] * 6, hidden_0), live) == 4
