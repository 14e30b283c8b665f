"""Each candidate a GPA planner considers keeps the reason it was kept or dropped (issue 14),
on scenes whose answer is known: a 50 mm box under a 20 mm cup, a 12 mm slab, a ball."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from core.grasps import Prefilter
from core.planners import get_planner
from core.planners.gpa import GPAConfig, reason_of, reasons_text
from core.planners.gpa.planners import GPAPlanner, SuctionPlanner, ThreeFingerPlanner
from tests.core.planners.gpa.shapes import Ball, Cuboid, render_shapes

BOX = Cuboid(0.0, 0.0, (0.05, 0.05, 0.05))
CUP = GPAConfig().suction.cup_radius
GRID = 0.0015  # m: the mask's 1 mm grid and the key's rounding


@pytest.fixture(scope="module")
def box_scene():
    return render_shapes((BOX,), name="box")


def _point(key: str) -> np.ndarray:
    """The millimetre point of an ``sc:<object>:x,y,z`` key, in metres."""
    return np.array([float(v) for v in key.split(":")[-1].split(",")]) / 1000.0


def test_every_candidate_has_one_reason_and_the_kept_ones_are_the_grasp_set(box_scene) -> None:
    for name in ("gpa", "suction", "three_finger", "cluster", "bbox"):
        result = get_planner(name).plan_with_report(box_scene)
        reasons = result.reasons()
        keys = [r.key for r in reasons]
        assert len(keys) == len(set(keys)), name  # one reason per candidate
        assert {r.key for r in reasons if r.kept} == set(map(str, result.grasps.keys)), name
        for report in result.objects:
            drops = [r for r in report.candidates if not r.kept]
            counted = sum(report.dropped.values())
            assert len(drops) <= counted + len(report.candidates), name


def test_the_cups_off_the_top_face_are_dropped_and_the_ones_inside_it_kept() -> None:
    # a 26 x 80 mm top face: the skeleton runs along it, and the 20 mm cup fits only near the middle line
    bar = Cuboid(0.0, 0.0, (0.026, 0.08, 0.04))
    result = SuctionPlanner().plan_with_report(render_shapes((bar,), name="bar"))
    points = [r for r in result.reasons() if r.key.startswith("sc:1:") and "face" not in r.key]
    top = [r for r in points if abs(_point(r.key)[2] - bar.size[2]) < 0.003]
    off = [r for r in top if r.reason == "cup disc off the face"]
    kept = [r for r in top if r.kept]
    assert off and kept
    room = np.array(bar.size[:2]) / 2 - CUP  # how far the cup's centre may go from the middle: 3, 30 mm
    for r in kept:
        assert np.all(np.abs(_point(r.key)[:2]) <= room + GRID), r
        assert r.reason.startswith("valid, quality ")
    for r in off:
        assert np.any(np.abs(_point(r.key)[:2]) > room - GRID), r
    centre = min(kept, key=lambda r: np.linalg.norm(_point(r.key)[:2]))
    assert np.linalg.norm(_point(centre.key)[:2]) < 0.003  # the face centre is kept


def test_the_cap_keeps_the_best_and_names_the_rest(box_scene) -> None:
    result = SuctionPlanner(GPAConfig(max_candidates_per_object=2)).plan_with_report(box_scene)
    assert len(result.grasps) == 2
    capped = [r for r in result.reasons() if r.reason == "not among the object's 2 best"]
    assert capped and all(not r.kept for r in capped)
    full = SuctionPlanner().plan_with_report(box_scene).grasps
    quality = dict(zip(map(str, full.keys), full.quality))
    assert min(quality[k] for k in map(str, result.grasps.keys)) >= max(quality[r.key] for r in capped)


def test_a_rejected_mode_drops_all_its_candidates_with_the_decisions_reason(box_scene) -> None:
    plain = GPAPlanner().plan_with_report(box_scene)
    assert plain.objects[0].mode == "suction"
    kept = [r for r in plain.reasons() if r.kept]
    valid = {str(k) for k, p in zip(plain.grasps.keys, plain.grasps.prefilter) if p == Prefilter.OK}
    assert kept and all(r.mode == "suction" for r in kept)
    for r in kept:
        if r.key in valid:
            assert r.reason.startswith("valid, quality ")
        else:
            assert r.reason.startswith("colliding: ") and "scene points inside the gripper" in r.reason
    # no candidate of any mode reaches quality 0.999: every mode's candidates are dropped, each with the
    # decision's reason, and the set is empty
    strict = GPAPlanner(GPAConfig(min_quality=0.999)).plan_with_report(box_scene)
    assert len(strict.grasps) == 0 and strict.objects[0].mode == ""
    reasons = strict.reasons()
    assert not any(r.kept for r in reasons)
    for mode in ("suction", "cluster", "bbox"):
        made = [r for r in reasons if r.mode == mode and r.reason.startswith(f"{mode} not taken: best quality ")]
        assert made, mode
        assert all(r.reason.endswith("< 0.999") for r in made)
    sc_kept_before = {r.key for r in kept}
    assert sc_kept_before <= {r.key for r in reasons if r.mode == "suction"}


def test_an_object_too_wide_for_the_open_hand_is_dropped_whole() -> None:
    ball = render_shapes((Ball(0.0, 0.0, 0.025),), name="ball")
    narrow = GPAConfig(three_finger=replace(GPAConfig().three_finger, max_diameter=0.03))
    result = ThreeFingerPlanner(narrow).plan_with_report(ball)
    assert len(result.grasps) == 0
    assert [(r.key, r.kept, r.reason) for r in result.reasons()] == [("ftf:1", False, "wider than the open hand")]
    assert "ftf:1  dropped: wider than the open hand" in reasons_text(result.objects)
    opened = ThreeFingerPlanner().plan_with_report(ball)
    assert len(opened.grasps) > 0 and all(r.kept for r in opened.reasons())


def test_the_inspector_says_why_the_selected_candidate_was_kept(box_scene) -> None:
    from app.planner_choice import picking_order_markdown, planner_explanation

    result = GPAPlanner().plan_with_report(box_scene)
    key = str(result.grasps.keys[0])
    assert reason_of(result.objects, key).kept
    rows = planner_explanation(result.grasps, key, result.objects, box_scene.table_z).features
    mode_row = next(row for row in rows if row.name == "mode")
    assert "this candidate kept: valid, quality" in mode_row.meaning
    assert "kept 6; dropped: face tilted away from the camera 1" in picking_order_markdown(result.objects, "gpa")
