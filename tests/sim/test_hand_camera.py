"""The near-field hand camera (seed 004): its pose, the rendered cloud, adjustment on it."""

from __future__ import annotations

import numpy as np
import pytest

from core.planners.adjust import COST_TERMS
from sim.hand_camera import HandCameraConfig, adjust_near_field, pregrasp_pose, render_near_field
from sim.world import World
from tests.sim.conftest import BOX, top_down_grasp

CLEAN = HandCameraConfig(width=160, height=120, noise=None)


def test_the_camera_looks_along_the_approach_from_beside_the_palm():
    T = top_down_grasp(0.0, 0.0, 0.02)
    camera = HandCameraConfig()
    T_world_cam = pregrasp_pose(T, 0.1) @ camera.T_grasp_cam
    assert np.allclose(T_world_cam[:3, 2], [0.0, 0.0, -1.0])  # optical axis = approach
    assert np.allclose(T_world_cam[:3, :3], T[:3, :3])
    assert T_world_cam[2, 3] == pytest.approx(0.02 + 0.1 + 0.1034)  # pregrasp 10 cm back, flange above the TCP
    K = camera.intrinsics()
    assert 2 * np.degrees(np.arctan(camera.width / 2 / K[0, 0])) == pytest.approx(90.0)
    with pytest.raises(ValueError, match=r"HandCameraConfig\.fov_x_deg"):
        HandCameraConfig(fov_x_deg=180.0)


def test_the_near_field_cloud_sees_the_cube_top_at_its_height(box_world: World):
    view = render_near_field(box_world, pregrasp_pose(top_down_grasp(0.0, 0.0, 0.03)), CLEAN)
    points = view.points_world
    on_cube = points[(np.abs(points[:, 0]) < BOX / 2 - 0.004) & (np.abs(points[:, 1]) < BOX / 2 - 0.004)]
    assert on_cube.shape[0] > 50
    assert np.allclose(on_cube[:, 2], BOX, atol=0.002)
    table = points[np.hypot(points[:, 0], points[:, 1]) > 0.06]
    assert table.shape[0] > 50 and np.allclose(table[:, 2], 0.0, atol=0.003)


def test_noise_is_seeded(box_world: World):
    camera = HandCameraConfig(width=160, height=120)
    T = pregrasp_pose(top_down_grasp(0.0, 0.0, 0.03))
    a, b = render_near_field(box_world, T, camera, seed=1), render_near_field(box_world, T, camera, seed=1)
    c = render_near_field(box_world, T, camera, seed=2)
    assert np.array_equal(a.depth, b.depth, equal_nan=True)
    assert not np.array_equal(a.depth, c.depth, equal_nan=True)


def test_adjustment_on_the_near_field_view_moves_an_offset_grasp_onto_the_cube(box_world: World):
    T = top_down_grasp(0.015, 0.012, 0.03)
    result, view = adjust_near_field(box_world, T, 0.06, "local", camera=HandCameraConfig(width=320, height=240))
    assert view.points_world.shape[0] > 0
    assert result.status == "adjusted"
    assert np.linalg.norm(result.T_adjusted[:2, 3]) < np.linalg.norm(T[:2, 3])
    assert result.terms_after[COST_TERMS.index("collision_count")] <= result.terms_before[COST_TERMS.index("collision_count")]


def test_an_empty_near_field_view_is_a_reason_not_a_traceback(box_world: World):
    camera = HandCameraConfig(width=64, height=48, noise=None, far=0.05)  # sees nothing beyond 5 cm
    result, view = adjust_near_field(box_world, top_down_grasp(0.0, 0.0, 0.03), 0.06, camera=camera)
    assert view.points_world.shape[0] == 0
    assert result.status == "no_points" and "near-field view" in result.reason
    assert np.array_equal(result.T_adjusted, result.T_initial)
