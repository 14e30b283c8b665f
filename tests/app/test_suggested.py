""""After a label: suggested": among the shown, prefilter-OK candidates, the k-center step of
core.ranking.active.diverse_next (the unlabeled one farthest in standardised feature space from the
labeled ones; a scene's first pick is a draw seeded by its name)."""

from __future__ import annotations

import zlib

import numpy as np

from app.state import ADVANCE_MODES, ClientState, compute_mask, suggested_target
from core.ranking.active import diverse_next
from tests.app.test_view_model import make_grasps

# make_grasps: features row i = (2i, 2i + 1), scores [0.5, 2.0, -1.0, 2.0, 0.0, 1.0],
# prefilter [0, 0, 1, 3, 0, 2]: eligible 0, 1, 4, on one line at (0, 1), (2, 3), (8, 9).


def _state(labels: list[int], mask: list[bool] | None = None, scene: str | None = "single_000") -> ClientState:
    state = ClientState(grasps=make_grasps(), labels=np.array(labels, dtype=np.int64), grasps_scene=scene)
    state.mask = np.array(mask, dtype=bool) if mask is not None else compute_mask(state)
    return state


def test_suggested_is_offered_after_a_label() -> None:
    assert "suggested" in ADVANCE_MODES


def test_suggested_takes_the_farthest_prefilter_ok_from_the_labeled() -> None:
    assert suggested_target(_state([2, -1, -1, -1, -1, -1])) == 4  # 8 from 0 along the line; 1 is 2 from it
    assert suggested_target(_state([-1, -1, -1, -1, 0, -1])) == 0
    assert suggested_target(_state([2, -1, -1, -1, 0, -1])) == 1  # the last eligible one
    assert suggested_target(_state([1, 2, -1, -1, 0, -1])) is None  # every eligible one labeled
    assert suggested_target(ClientState()) is None


def test_a_scene_first_pick_is_drawn_seeded_by_its_name() -> None:
    eligible = np.array([True, True, False, False, True, False])
    grasps = make_grasps()
    for scene in ("single_000", "pile_003", "packed_017"):
        expected = diverse_next(grasps.features, grasps.scores, np.zeros(6, dtype=bool), eligible,
                                zlib.crc32(scene.encode()))
        assert suggested_target(_state([-1] * 6, scene=scene)) == expected in (0, 1, 4)
    # A label on a marked candidate (5, at (10, 11)) is no centre: still the scene's first draw.
    assert suggested_target(_state([-1, -1, -1, -1, -1, 2])) == suggested_target(_state([-1] * 6))


def test_suggested_follows_the_filters() -> None:
    hidden_4 = [True, True, True, True, False, True]
    assert suggested_target(_state([2, -1, -1, -1, -1, -1], hidden_4)) == 1  # 4 hidden: 1 is the only one left
