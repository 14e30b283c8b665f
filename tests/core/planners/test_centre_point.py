"""The centre-point planner (seed 003 §3.3): plane normals, poses, marked segments, segments without ids."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.grasps import Prefilter
from core.planners import get_planner, planner_for_key
from core.planners.centre_point import (
    STATUSES,
    CentrePointConfig,
    centre_grasp,
    plane_normal,
    plane_offset,
    standing_aspect,
    status_of,
)
from core.scene import Scene
from tests.core.synthetic import Box, render_scene

CONFIG = CentrePointConfig()


def test_three_points_on_a_tilted_plane_give_its_normal():
    n_true = np.array([0.3, -0.2, 0.9])
    n_true /= np.linalg.norm(n_true)
    u = np.cross(n_true, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n_true, u)
    origin = np.array([0.5, 0.1, 0.2])
    A, B, C = origin + 0.03 * u, origin - 0.02 * u + 0.04 * v, origin - 0.05 * v
    n = plane_normal(A, B, C)
    assert np.allclose(n, n_true, atol=1e-12)
    assert np.allclose(plane_normal(A, C, B), n_true)  # either winding faces up
    D = plane_offset(n, A)
    for p in (A, B, C):  # Formula 4: A x + B y + C z + D = 0 at all three points
        assert float(n @ p + D) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="collinear"):
        plane_normal(A, 2 * A - B, B)


def plate(normal_tilt_deg: float, size=(0.08, 0.04), spacing=0.002, centre=(0.5, 0.0, 0.05)) -> np.ndarray:
    """Points of a rectangular plate whose normal is tilted about world x by the given angle."""
    xs = np.arange(-size[0] / 2, size[0] / 2 + 1e-9, spacing)
    ys = np.arange(-size[1] / 2, size[1] / 2 + 1e-9, spacing)
    X, Y = np.meshgrid(xs, ys)
    flat = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    R = Rotation.from_euler("x", normal_tilt_deg, degrees=True).as_matrix()
    return flat @ R.T + np.asarray(centre)


def test_a_tilted_plate_is_grasped_along_its_normal_across_its_narrow_side():
    grasp = centre_grasp(plate(20.0), 0.0, CONFIG)
    assert grasp.status == "ok"
    expected = Rotation.from_euler("x", 20.0, degrees=True).as_matrix() @ [0.0, 0.0, 1.0]
    assert np.allclose(grasp.normal, expected, atol=1e-6)
    assert grasp.tilt_deg == pytest.approx(20.0, abs=1e-4)
    T = grasp.T_world_grasp
    assert np.allclose(T[:3, 2], -expected, atol=1e-6)  # approach against the normal
    assert abs(T[:3, 1] @ Rotation.from_euler("x", 20.0, degrees=True).as_matrix() @ [0.0, 1.0, 0.0]) == pytest.approx(1.0, abs=1e-6)
    assert grasp.width == pytest.approx(0.04 + CONFIG.width_clearance, abs=1e-6)  # the 4 cm side, opened 1 cm wider
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9) and np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    # The origin is grasp_depth behind the surface centre along the approach.
    assert np.allclose(T[:3, 3], grasp.centre - CONFIG.grasp_depth * expected, atol=1e-6)


def test_standing_small_and_degenerate_segments_are_marked():
    assert centre_grasp(plate(75.0), 0.0, CONFIG).status == "standing"
    assert centre_grasp(plate(0.0)[:10], 0.0, CONFIG).status == "too_small"
    line = np.c_[np.linspace(0.4, 0.6, 100), np.zeros(100), np.full(100, 0.05)]
    assert centre_grasp(line, 0.0, CONFIG).status in ("too_small", "no_plane")
    wide = plate(0.0, size=(0.2, 0.12))
    assert centre_grasp(wide, 0.0, CONFIG).status == "too_wide"


def test_a_segment_taller_than_it_is_wide_is_standing_even_with_a_level_top():
    # A 5 cm tall column with a 2 x 5 cm top (a tape roll on its rim, seen as its bounding
    # slab): the top's plane is level, but the top stands 2.5 times its narrow extent high.
    top = plate(0.0, size=(0.05, 0.02), centre=(0.5, 0.0, 0.05))
    side = plate(90.0, size=(0.05, 0.05), centre=(0.5, 0.01, 0.025))  # the face towards +y
    column = np.concatenate([top, side])
    assert standing_aspect(column, 1.0) == pytest.approx(0.05 / 0.02, rel=1e-6)
    assert centre_grasp(column, 0.0, CONFIG).status == "standing"
    assert centre_grasp(column, 0.0, replace(CONFIG, max_tilt_deg=90.0)).status == "standing"  # the aspect alone
    # The same box lying (2 cm high), and lying on something 10 cm up: 1.0 either way.
    for lift in (0.0, 0.1):
        box = np.concatenate([plate(0.0, size=(0.05, 0.02), centre=(0.5, 0.0, 0.02 + lift)),
                              plate(90.0, size=(0.05, 0.02), centre=(0.5, 0.01, 0.01 + lift))])
        assert standing_aspect(box, 1.0) == pytest.approx(1.0, rel=1e-6)
        assert centre_grasp(box, 0.0, CONFIG).status == "ok"


def two_boxes(segmented: bool = True) -> Scene:
    scene = render_scene(
        (Box(-0.06, 0.0, (0.04, 0.06, 0.05)), Box(0.07, 0.03, (0.05, 0.03, 0.03))),
        width=320, height=240, focal=300.0, eye=(0.0, 0.0, 0.6),
    )
    if segmented:
        return scene
    return Scene(name=scene.name, rgb=scene.rgb, depth=scene.depth, K=scene.K, T_world_cam=scene.T_world_cam,
                 table_z=scene.table_z, T_world_robot=scene.T_world_robot)


@pytest.mark.parametrize("segmented", [True, False])
def test_one_grasp_per_box_at_its_top_centre(segmented: bool):
    scene = two_boxes(segmented)
    planner = get_planner("centre_point")
    grasps = planner.plan(scene)
    assert len(grasps) == 2 and status_of(grasps) == ["ok", "ok"]
    assert all(k.startswith("centre:") for k in grasps.keys)
    centres = sorted(grasps.contacts_world[:, 0, :2].tolist())
    assert np.allclose(centres, [[-0.06, 0.0], [0.07, 0.03]], atol=0.004)
    tops = sorted(grasps.contacts_world[:, 0, 2].tolist())
    assert np.allclose(tops, [0.03, 0.05], atol=0.002)
    for T in grasps.T_world_grasp:
        assert T[2, 2] == pytest.approx(-1.0, abs=1e-3)  # top-down: the tops are level
    by_x = grasps.order()[np.argsort(grasps.T_world_grasp[grasps.order(), 0, 3])]
    clearance = CentrePointConfig().width_clearance
    assert grasps.width[by_x[0]] == pytest.approx(0.04 + clearance, abs=0.003)  # box 1 is 4 cm across x
    assert grasps.width[by_x[1]] == pytest.approx(0.03 + clearance, abs=0.003)
    assert np.all(grasps.prefilter == Prefilter.OK)


def test_keys_are_stable_and_recomputable():
    scene = two_boxes()
    planner = get_planner("centre_point")
    first, second = planner.plan(scene), planner.plan(scene)
    assert list(first.keys) == list(second.keys)
    again = planner_for_key(str(first.keys[1])).features_for_keys(scene, [first.keys[1]])
    assert np.allclose(again.T_world_grasp[0], first.T_world_grasp[1])
    with pytest.raises(ValueError, match="centre:1,1"):
        planner.features_for_keys(scene, ["centre:1,1"])


def test_marked_candidates_carry_their_reason_and_rank_last():
    flat = render_scene((Box(0.0, 0.0, (0.05, 0.05, 0.05)), Box(0.1, 0.0, (0.15, 0.12, 0.02))), width=320, height=240, focal=300.0)
    grasps = get_planner("centre_point").plan(flat)
    statuses = status_of(grasps)
    assert sorted(statuses) == ["ok", "too_wide"]
    marked = statuses.index("too_wide")
    assert grasps.prefilter[marked] == Prefilter.NOT_GRASPABLE
    assert grasps.order()[-1] == marked or grasps.quality[marked] == 0.0
    assert set(STATUSES) >= set(statuses)


def test_empty_scene_gives_an_empty_set():
    scene = render_scene((), width=160, height=120, focal=150.0)
    assert len(get_planner("centre_point").plan(scene)) == 0


def test_config_refuses_bad_values():
    with pytest.raises(ValueError, match=r"CentrePointConfig\.max_tilt_deg"):
        CentrePointConfig(max_tilt_deg=120.0)
    with pytest.raises(ValueError, match=r"CentrePointConfig\.min_segment_points"):
        CentrePointConfig(min_segment_points=0)
    assert math.isclose(CONFIG.max_tilt_deg, 60.0)
