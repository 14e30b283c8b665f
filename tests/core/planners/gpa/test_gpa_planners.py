"""GPA planners on scenes whose answer is known: a box, a ball, a cuboid (seed 000 §3.3-3.6)."""

from __future__ import annotations

import numpy as np
import pytest

from core.grasps import Prefilter
from core.planners import get_planner, planner_for_key
from core.planners.gpa import METRIC_NAMES, candidate_kinds, candidate_modes, metric_registry
from core.planners.gpa.config import GPAConfig
from core.planners.gpa.segments import scene_segments
from core.planners.gpa.two_finger import bbox_corners
from tests.core.planners.gpa.shapes import Ball, Cuboid, render_shapes

BOX = Cuboid(0.0, 0.0, (0.05, 0.05, 0.05))
BALL = Ball(0.0, 0.0, 0.025)
CUBOID = Cuboid(0.0, 0.0, (0.06, 0.04, 0.05))


@pytest.fixture(scope="module")
def box_scene():
    return render_shapes((BOX,), name="box")


@pytest.fixture(scope="module")
def ball_scene():
    return render_shapes((BALL,), name="ball")


@pytest.fixture(scope="module")
def cuboid_scene():
    return render_shapes((CUBOID,), name="cuboid")


def _best(grasps):
    valid = np.flatnonzero(grasps.prefilter == Prefilter.OK)
    assert valid.size, "no valid candidate"
    return int(valid[np.argmax(grasps.quality[valid])])


def test_box_gets_a_suction_point_at_its_top_face_centre(box_scene) -> None:
    grasps = get_planner("suction").plan(box_scene)
    assert grasps.kind == "suction" and len(grasps) > 0
    best = _best(grasps)
    point = grasps.T_world_grasp[best][:3, 3]
    np.testing.assert_allclose(point, [0.0, 0.0, 0.05], atol=0.003)
    approach = grasps.T_world_grasp[best][:3, 2]
    assert np.degrees(np.arccos(-approach[2])) < 3.0  # straight down into the top face
    np.testing.assert_allclose(grasps.contacts_world[best, 0], point)
    assert np.isnan(grasps.contacts_world[best, 1:]).all()  # one contact for a cup


def test_every_suction_disc_lies_inside_the_top_face(box_scene) -> None:
    grasps = get_planner("suction").plan(box_scene)
    cup = GPAConfig().suction.cup_radius
    points = grasps.T_world_grasp[:, :3, 3]
    top = np.abs(points[:, 2] - BOX.size[2]) < 0.002
    # a disc of the cup's radius fits inside the 50 mm face: centre at most 25 - 10 mm out (+1 mm grid)
    assert np.all(np.abs(points[top, :2]) <= BOX.size[0] / 2 - cup + 0.0015)


def test_ball_gets_three_contacts_below_its_equator_120_degrees_apart(ball_scene) -> None:
    grasps = get_planner("three_finger").plan(ball_scene)
    assert grasps.kind == "three_finger" and len(grasps) > 0
    centre = np.array([BALL.x, BALL.y])
    for contacts in grasps.contacts_world:
        assert np.all(contacts[:, 2] < BALL.radius)  # below the equator
        assert np.all(contacts[:, 2] > 0.0)
        offsets = contacts[:, :2] - contacts[:, :2].mean(axis=0)
        angles = np.sort(np.degrees(np.arctan2(offsets[:, 1], offsets[:, 0])) % 360)
        gaps = np.diff(np.append(angles, angles[0] + 360))
        np.testing.assert_allclose(gaps, 120.0, atol=12.0)  # an ellipse fit of a circle: near 120
        np.testing.assert_allclose(contacts[:, :2].mean(axis=0), centre, atol=0.005)
    np.testing.assert_allclose(np.linalg.norm(grasps.contacts_world[:, :, :2] - centre, axis=2), BALL.radius,
                               atol=0.004)


def test_cuboid_bbox_walls_are_its_faces(cuboid_scene) -> None:
    obj = scene_segments(cuboid_scene).objects[0]
    corners, upper, lower = bbox_corners(obj, GPAConfig().two_finger_planner, 0.002)
    half = np.array(CUBOID.size[:2]) / 2
    expected = np.array([[sx * half[0], sy * half[1]] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    for corner in expected:
        assert np.linalg.norm(corners - corner, axis=1).min() < 0.003
    np.testing.assert_allclose(upper.max(), CUBOID.size[2], atol=0.003)
    assert np.all(lower < upper)
    grasps = get_planner("bbox").plan(cuboid_scene)
    assert len(grasps) > 0 and grasps.kind == "two_finger"
    contacts = grasps.contacts_world[:, :2, :2]
    on_x_faces = np.abs(np.abs(contacts[..., 0]) - half[0]) < 0.003
    on_y_faces = np.abs(np.abs(contacts[..., 1]) - half[1]) < 0.003
    assert np.all(on_x_faces | on_y_faces)
    distance = np.linalg.norm(grasps.contacts_world[:, 0] - grasps.contacts_world[:, 1], axis=1)
    np.testing.assert_allclose(np.sort(np.unique(np.round(distance, 2))), [0.04, 0.06], atol=0.004)
    margin, max_width = GPAConfig().two_finger_planner.opening_margin, GPAConfig().two_finger.max_width
    # the opening clears the walls by the margin a side (and the box's noisy points in the finger strip)
    assert np.all(grasps.width >= distance + 2 * margin - 1e-9) and np.all(grasps.width <= max_width)
    assert np.all(grasps.width <= distance + 2 * margin + 0.004)
    np.testing.assert_allclose(grasps.T_world_grasp[:, 2, 3], obj.centroid[2], atol=1e-9)  # grip at CoG_z


def test_cluster_pairs_opposite_faces_of_the_cuboid(cuboid_scene) -> None:
    grasps = get_planner("cluster").plan(cuboid_scene)
    assert len(grasps) > 0
    closing = grasps.T_world_grasp[:, :3, 1]
    assert np.all(np.abs(closing[:, 2]) < 1e-9)  # horizontal closing
    wall_angle = grasps.features[:, METRIC_NAMES.index("wall_angle")]
    assert np.all(wall_angle <= 15.0)
    distance = np.linalg.norm(grasps.contacts_world[:, 0] - grasps.contacts_world[:, 1], axis=1)
    assert np.all(np.abs(distance - 0.04) < 0.005) or np.any(np.abs(distance - 0.06) < 0.005)


def test_decision_takes_three_fingers_for_the_ball_and_suction_for_the_box(box_scene, ball_scene) -> None:
    ball = get_planner("gpa").plan_with_report(ball_scene)
    box = get_planner("gpa").plan_with_report(box_scene)
    assert ball.objects[0].mode == "three_finger" and ball.objects[0].round
    assert box.objects[0].mode == "suction" and not box.objects[0].round
    assert "round" in ball.objects[0].why and "not round" in box.objects[0].why
    assert set(candidate_kinds(ball.grasps)) == {"three_finger"}
    assert set(candidate_modes(box.grasps)) == {"suction"}
    assert all(key.startswith("gpa:sc:1:") for key in box.grasps.keys)


def test_a_face_too_small_for_the_cup_falls_to_two_fingers() -> None:
    slab = Cuboid(0.0, 0.0, (0.012, 0.06, 0.05))  # a 12 mm top: the 20 mm cup cannot fit
    result = get_planner("gpa").plan_with_report(render_shapes((slab,), name="slab"))
    report = result.objects[0]
    assert report.attempts[0][0] == "suction" and report.attempts[0][1] != "ok"
    assert "cup" in report.attempts[0][1] or "face" in report.attempts[0][1]
    assert report.mode in ("cluster", "bbox")
    assert set(candidate_kinds(result.grasps)) == {"two_finger"}
    assert "suction" in report.why
    # the line plan prints: kept candidates, and the dropped ones by reason
    assert f"kept {report.n_candidates}" in report.summary() and "dropped: " in report.summary()
    assert sum(report.dropped.values()) > 0


def test_no_segments_and_a_handful_of_points_give_reasons_not_tracebacks() -> None:
    table_only = render_shapes((), name="table")  # segmentation all 0: no segments
    for scene in (table_only, replace_segmentation(table_only)):
        result = get_planner("gpa").plan_with_report(scene)
        assert len(result.grasps) == 0 and result.objects == ()
        assert result.grasps.feature_names == METRIC_NAMES
    tiny = render_shapes((BOX, Cuboid(0.1, 0.05, (0.004, 0.004, 0.004))), name="tiny")
    result = get_planner("gpa").plan_with_report(tiny)
    tiny_report = next(r for r in result.objects if r.id == 2)
    assert tiny_report.pick_rank == -1 and "points" in tiny_report.why
    assert "not planned" in tiny_report.summary()
    assert {r.id for r in result.objects} == {1, 2}


def test_without_segmentation_dbscan_finds_the_two_objects() -> None:
    # a 25 mm ball (a 20 mm one has no ring below its equator 20 mm above the table, where the
    # project hand's fingertips clear it: ThreeFingerConfig.min_contact_height)
    scene = render_shapes((BOX, Ball(0.1, 0.05, 0.025)), name="two")
    result = get_planner("gpa").plan_with_report(replace_segmentation(scene))
    assert result.source == "dbscan"
    assert len(result.objects) == 2
    modes = {r.mode for r in result.objects}
    assert modes == {"suction", "three_finger"}


def replace_segmentation(scene):
    from core.scene import Scene

    return Scene(name=scene.name, rgb=scene.rgb, depth=scene.depth, K=scene.K, T_world_cam=scene.T_world_cam,
                 table_z=scene.table_z, T_world_robot=scene.T_world_robot, segmentation=None)


@pytest.mark.parametrize("name", ["gpa", "suction", "three_finger", "cluster", "bbox"])
def test_features_for_keys_recomputes_the_same_candidates(name, box_scene, ball_scene) -> None:
    planner = get_planner(name)
    scene = ball_scene if name == "three_finger" else box_scene
    grasps = planner.plan(scene)
    assert len(grasps) > 0
    keys = list(grasps.keys[::-1][:5])
    again = planner.features_for_keys(scene, keys)
    assert list(again.keys) == keys
    index = [grasps.index_of(k) for k in keys]
    np.testing.assert_array_equal(again.features, grasps.features[index])
    np.testing.assert_array_equal(again.T_world_grasp, grasps.T_world_grasp[index])
    assert type(planner_for_key(keys[0])) is type(planner)
    with pytest.raises(ValueError, match="no such"):
        planner.features_for_keys(scene, [f"{planner.key_prefix}:9:0,0,0"])


def test_plans_are_deterministic(box_scene) -> None:
    a, b = get_planner("gpa").plan(box_scene, seed=3), get_planner("gpa").plan(box_scene, seed=3)
    assert list(a.keys) == list(b.keys)
    np.testing.assert_array_equal(a.features, b.features)


def test_metric_registry_names_every_column_with_a_unit() -> None:
    registry = metric_registry()
    assert tuple(info.name for info in registry) == METRIC_NAMES
    assert all(info.unit for info in registry)
    d_cog = registry[METRIC_NAMES.index("d_cog")]
    assert d_cog.rating(0.002) == "green" and d_cog.rating(0.05) == "red"
    assert get_planner("gpa").metrics() == registry


def test_gpa_runs_on_every_shipped_scene_deterministically() -> None:
    from core.scene_io import load_scene, shipped_scene_names, static_scenes_dir

    planner = get_planner("gpa")
    for name in shipped_scene_names():
        scene = load_scene(static_scenes_dir() / name)
        result = planner.plan_with_report(scene)
        assert result.source == "segmentation" and result.objects, name
        assert all(report.why for report in result.objects), name  # every object says why
        kinds = set(candidate_kinds(result.grasps))
        assert kinds <= {"suction", "three_finger", "two_finger"}, name
        if name.startswith("pile"):  # open3d's RANSAC once gave other planes from run to run here
            again = planner.plan(scene)
            assert list(again.keys) == list(result.grasps.keys), name


def test_three_fingers_collide_where_the_open_fingers_come_down_on_a_neighbour() -> None:
    # the project hand opens to one spread (tips 66 mm out): a box 45 mm from a 25 mm ball's axis is
    # under a finger that points at it, one 105 mm away is under none
    def ball_rows(shapes):
        grasps = get_planner("three_finger").plan(render_shapes(shapes, name="ball_and_box"))
        return {str(k): int(p) for k, p in zip(grasps.keys, grasps.prefilter) if str(k).startswith("ftf:1:")}

    alone = ball_rows((BALL,))
    near = ball_rows((BALL, Cuboid(0.06, 0.0, (0.03, 0.03, 0.04))))
    far = ball_rows((BALL, Cuboid(0.12, 0.0, (0.03, 0.03, 0.04))))
    assert alone and set(alone.values()) == {int(Prefilter.OK)}
    assert set(far.values()) == {int(Prefilter.OK)}
    pointing = [k for k in near if k.endswith(":0")]  # finger 0 at 0 deg: straight at the box (+x)
    assert pointing and all(near[k] == Prefilter.COLLIDING for k in pointing)
    assert 0 < sum(p == Prefilter.COLLIDING for p in near.values()) < len(near)
