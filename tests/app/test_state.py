"""The client state's pure functions: stepping, next unlabeled, masks and labels."""

from __future__ import annotations

import numpy as np

from app.state import (
    ClientState,
    compute_mask,
    counts_line,
    index_of_key,
    labels_of,
    next_unlabeled_target,
    selected_key,
    step_target,
)
from app.view_model import FilterState
from tests.app.test_view_model import make_grasps


def state_of(labels: list[int], order: str = "filtered", mask: list[bool] | None = None) -> ClientState:
    grasps = make_grasps()
    state = ClientState(grasps=grasps, order=order, labels=np.array(labels, dtype=np.int64))
    state.mask = np.array(mask, dtype=bool) if mask is not None else compute_mask(state)
    return state


def test_step_walks_the_shown_order_and_wraps() -> None:
    state = state_of([-1] * 6)
    order = state.grasps.order().tolist()  # type: ignore[union-attr]
    seen = []
    for _ in range(7):
        state.selected = step_target(state, +1)
        seen.append(state.selected)
    assert seen == order + order[:1]
    state.selected = None
    assert step_target(state, -1) == order[-1]
    hidden = state_of([-1] * 6, mask=[True, False, True, True, False, True])
    walked = []
    for _ in range(4):
        hidden.selected = step_target(hidden, +1)
        walked.append(hidden.selected)
    assert walked == [i for i in order if hidden.mask[i]]
    hidden.order = "score"
    hidden.selected = None
    assert step_target(hidden, +1) == order[0]


def test_next_unlabeled_continues_after_the_selection() -> None:
    state = state_of([-1] * 6)
    order = state.grasps.order().tolist()  # type: ignore[union-attr]
    state.labels[order[1]] = 2
    state.selected = order[0]
    assert next_unlabeled_target(state) == order[2]  # skips the labeled one
    state.selected = order[-1]
    assert next_unlabeled_target(state) == order[0]  # wraps to the first unlabeled
    state.labels[:] = 0
    assert next_unlabeled_target(state) is None
    assert step_target(ClientState(), +1) is None and next_unlabeled_target(ClientState()) is None


def test_labels_keys_and_counts() -> None:
    grasps = make_grasps()
    key = str(grasps.keys[3])
    labels, sources = labels_of(grasps, {key: (2, "human"), "edge:no:such": (0, "auto")})
    assert labels.tolist() == [-1, -1, -1, 2, -1, -1] and sources == {key: "human"}
    state = ClientState(grasps=grasps, labels=labels, filters=FilterState(labels="labeled"))
    state.mask = compute_mask(state)
    assert state.mask.tolist() == [False, False, False, True, False, False]
    assert counts_line(state).startswith("**1 of 1 shown labeled**")
    assert index_of_key(state, key) == 3 and index_of_key(state, "nope") is None
    state.selected = 3
    assert selected_key(state) == key
