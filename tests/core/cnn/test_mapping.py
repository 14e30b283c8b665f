"""Rectangle on the image <-> top-down grasp in the world (core.cnn.mapping)."""

from __future__ import annotations

import numpy as np
import pytest

from core.cnn.mapping import MappingConfig, grasps_to_rectangles, rectangles_to_grasps
from core.cnn.rectangles import Rectangles
from core.scene import world_to_pixels
from core.transforms import look_at
from tests.utils import FOCAL, box_scene


def test_rectangle_over_the_box_is_a_grasp_below_its_top():
    scene = box_scene()  # 5 cm cube at the origin, camera 0.6 m above, looking down
    centre_px, _ = world_to_pixels(np.array([[0.0, 0.0, 0.05]]), scene.K, scene.T_world_cam)
    width_px = 0.07 * FOCAL / 0.55  # 7 cm on the box's top plane (0.55 m from the camera)
    rect = Rectangles(centre_px, np.zeros(1), np.array([width_px]), np.array([0.02 * FOCAL / 0.55]))
    grasps = rectangles_to_grasps(scene, rect)
    assert grasps.z_top[0] == pytest.approx(0.05, abs=1e-6)
    np.testing.assert_allclose(grasps.T_world_grasp[0, :3, 3], [0.0, 0.0, 0.03], atol=1e-6)  # 2 cm below the top
    assert grasps.opening_m[0] == pytest.approx(0.07, abs=1e-6)
    assert grasps.finger_m[0] == pytest.approx(0.02, abs=1e-6)
    R = grasps.T_world_grasp[0, :3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1])  # approach straight down
    # The closing axis is the image's u direction laid on the table.
    u_dir, _ = world_to_pixels(np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.05] + R[:, 1] * 0.01]), scene.K,
                               scene.T_world_cam)
    step = u_dir[1] - u_dir[0]
    assert abs(step[1]) < 1e-6 and abs(step[0]) > 1.0


def test_too_wide_rectangles_are_clipped_to_the_stroke():
    scene = box_scene()
    rect = Rectangles(np.array([[80.0, 60.0]]), np.zeros(1), np.array([60.0]), np.array([5.0]))
    grasps = rectangles_to_grasps(scene, rect, MappingConfig())
    assert grasps.opening_m[0] > 0.08
    assert grasps.width[0] == pytest.approx(0.08)


def test_round_trip_through_the_world_is_exact_looking_down():
    scene = box_scene()
    rng = np.random.default_rng(0)
    rects = Rectangles(rng.uniform(40, 120, (25, 2)), rng.uniform(-1.5, 1.5, 25), rng.uniform(5, 40, 25),
                       rng.uniform(3, 10, 25))
    grasps = rectangles_to_grasps(scene, rects)
    back = grasps_to_rectangles(scene, grasps.T_world_grasp, grasps.opening_m, grasps.finger_m, grasps.z_top)
    np.testing.assert_allclose(back.centre, rects.centre, atol=1e-6)
    np.testing.assert_allclose(back.width, rects.width, atol=1e-6)
    np.testing.assert_allclose(back.height, rects.height, atol=1e-6)
    np.testing.assert_allclose(np.cos(2 * (back.angle - rects.angle)), 1.0, atol=1e-9)


def test_round_trip_oblique_camera_stays_within_the_metric():
    scene = box_scene()
    T_world_cam = look_at([0.0, -0.35, 0.5], [0.0, 0.0, 0.0], up=(0.0, 0.0, 1.0))
    oblique = type(scene)(name="oblique", rgb=scene.rgb, depth=scene.depth, K=scene.K, T_world_cam=T_world_cam,
                          table_z=0.0)
    rng = np.random.default_rng(1)
    rects = Rectangles(rng.uniform(50, 110, (25, 2)), rng.uniform(-1.5, 1.5, 25), rng.uniform(10, 30, 25),
                       rng.uniform(4, 8, 25))
    grasps = rectangles_to_grasps(oblique, rects)
    back = grasps_to_rectangles(oblique, grasps.T_world_grasp, grasps.opening_m, grasps.finger_m, grasps.z_top)
    np.testing.assert_allclose(back.centre, rects.centre, atol=1e-6)
    from core.cnn.rectangles import rectangle_matches

    for i in range(len(rects)):
        assert rectangle_matches(back.subset([i]), rects.subset([i]))[0]


def test_row_percentile_matches_numpy():
    from core.cnn.mapping import _row_percentile

    rng = np.random.default_rng(2)
    values = rng.normal(size=(40, 45))
    values[rng.random(values.shape) < 0.3] = np.nan
    values[3] = np.nan
    values[5, 1:] = np.nan
    for p in (0.0, 37.5, 90.0, 100.0):
        got = _row_percentile(values, p, -7.0)
        want = np.array([np.nanpercentile(r, p) if np.isfinite(r).any() else -7.0 for r in values])
        np.testing.assert_allclose(got, want, atol=1e-12)
