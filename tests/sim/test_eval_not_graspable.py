"""The eval never executes a candidate its planner marked NOT_GRASPABLE (seed 003: standing, too wide): it says why."""

from __future__ import annotations

from core.grasps import Prefilter
from core.planners import get_planner
from core.planners.centre_point import status_of
from sim.evaluate import NOT_ATTEMPTS, marked_reason
from tests.core.synthetic import Box, render_scene


def test_a_marked_centre_point_candidate_gives_its_reason_and_is_not_an_attempt():
    wide = render_scene((Box(0.0, 0.0, (0.15, 0.12, 0.02)),), width=320, height=240, focal=300.0)
    grasps = get_planner("centre_point").plan(wide)
    assert status_of(grasps) == ["too_wide"] and grasps.prefilter[0] == Prefilter.NOT_GRASPABLE
    assert marked_reason(grasps, 0).startswith("too_wide (the segment's narrow extent is wider")
    assert "not_graspable" in NOT_ATTEMPTS  # such a row ends the round and counts as no attempt
