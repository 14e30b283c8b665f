"""The client state's pure functions: stepping, next unlabeled, masks and labels."""

from __future__ import annotations

import numpy as np

from app.state import (
    ClientState,
    compute_mask,
    counts_line,
    drawn_mask,
    index_of_key,
    labels_of,
    next_unlabeled_target,
    nothing_shown_reason,
    resume_view,
    selected_key,
    step_target,
)
from app.view_model import FilterState
from tests.app.test_view_model import make_grasps


def state_of(labels: list[int], order: str = "score", mask: list[bool] | None = None) -> ClientState:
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
    hidden.order = "score"  # both orders walk the shown candidates only (issue 13 §8)
    hidden.selected = None
    assert step_target(hidden, +1) == next(i for i in order if hidden.mask[i])


def test_quality_order_walks_the_shown_by_quality() -> None:
    state = state_of([-1] * 6, order="quality", mask=[True, True, False, True, True, True])
    grasps = state.grasps
    assert grasps is not None
    # Oracle by hand: unmarked (prefilter 0) first, each part by descending quality.
    shown = [i for i in range(6) if state.mask[i]]
    expected = sorted(shown, key=lambda i: (grasps.prefilter[i] != 0, -grasps.quality[i]))
    walked = []
    for _ in range(len(shown)):
        state.selected = step_target(state, +1)
        walked.append(state.selected)
    assert walked == expected


def test_next_unlabeled_is_the_best_shown_unlabeled() -> None:
    state = state_of([-1] * 6)
    order = state.grasps.order().tolist()  # type: ignore[union-attr]
    state.labels[order[0]] = 2
    state.selected = order[3]
    assert next_unlabeled_target(state) == order[1]  # the best unlabeled, not the one after the selection
    state.mask[order[1]] = False  # hidden candidates are skipped
    assert next_unlabeled_target(state) == order[2]
    state.labels[:] = 0
    assert next_unlabeled_target(state) is None
    assert step_target(ClientState(), +1) is None and next_unlabeled_target(ClientState()) is None


def test_drawn_mask_keeps_the_best_and_every_labeled(monkeypatch) -> None:
    import app.state as app_state

    state = state_of([-1] * 6)
    order = state.grasps.order().tolist()  # type: ignore[union-attr]
    state.density = "all"
    assert drawn_mask(state).all()
    # The offered densities are hundreds; a limit of 2 shows the rule on six candidates.
    monkeypatch.setattr(app_state, "density_limit", lambda density: None if density == "all" else int(density))
    state.density = "2"
    state.labels[order[4]] = 1
    assert sorted(np.flatnonzero(drawn_mask(state)).tolist()) == sorted([order[0], order[1], order[4]])
    state.mask[order[0]] = False  # never a candidate the filters hide
    drawn = drawn_mask(state)
    assert not drawn[order[0]] and drawn[order[1]] and drawn[order[2]] and drawn[order[4]]


def test_nothing_shown_says_why() -> None:
    assert "planned" in nothing_shown_reason(ClientState())
    state = state_of([-1] * 6, mask=[False] * 6)
    assert "filters hide all 6" in nothing_shown_reason(state)
    state = state_of([-1] * 6)
    assert "Select a candidate first" in nothing_shown_reason(state)


def test_resume_view_carries_the_planner_and_colour_settings() -> None:
    state = ClientState(sample_size=1_000, seed=7, ranker="m.json", color_by="label", density="all")
    assert resume_view(state) == {
        "sample_size": 1_000, "seed": 7, "ranker": "m.json", "color_by": "label", "density": "all",
    }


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


def test_presenting_needs_a_labeler_name() -> None:
    from app.permissions import Access, Permission, refusal

    assert refusal(Permission.PRESENT, Access(unlocked=True, labeler=None), "Present") is not None
    assert refusal(Permission.PRESENT, Access(unlocked=True, labeler="ada"), "Present") is None
    assert refusal(Permission.PRESENT, Access(unlocked=False, labeler="ada"), "Present") is not None
