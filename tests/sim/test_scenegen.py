"""The scene generator: geometry of the rendered images, rebuildable objects, determinism."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from core.scene import Scene, world_to_pixels
from core.scene_io import (
    COLOR_PNG,
    DEPTH_PNG,
    SCENE_FILES,
    SEGMENTATION_PNG,
    load_scene,
    save_scene,
)
from sim.bullet import connect_direct
from sim.objects import (
    base_link_pose,
    collision_vertices,
    is_held_out,
    load_object,
    random_rotation,
)
from sim.scenegen import (
    CameraConfig,
    SceneGenConfig,
    add_table,
    depth_buffer_to_metric,
    generate_scene,
    projection_matrix,
    render,
    view_matrix,
)

TABLE_TOLERANCE = 0.002  # m (issue 2: table pixels within 2 mm of table_z)
AABB_MARGIN = 0.005  # m (issue 2: segmentation pixels inside the AABB + 5 mm)
SUNK_TOLERANCE = 0.004  # m of interpenetration with the table that still counts as resting

# Noise-free scenes of every kind, under different camera poses.
CLEAN_CASES = {
    "single": SceneGenConfig(kind="single", noise=None),
    "packed": SceneGenConfig(
        kind="packed", noise=None, camera=CameraConfig(azimuth_deg=30, elevation_deg=48, distance=0.8)
    ),
    "pile": SceneGenConfig(
        kind="pile", noise=None, table_z=0.1,
        camera=CameraConfig(azimuth_deg=-120, elevation_deg=60, distance=0.6),
    ),
}


@pytest.fixture(scope="module", params=sorted(CLEAN_CASES))
def clean_scene(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """A generated noise-free scene, saved and loaded back (so mm quantisation is included)."""
    config = CLEAN_CASES[request.param]
    scene = generate_scene(config, seed=7, index=1)
    return load_scene(save_scene(scene, tmp_path_factory.mktemp("clean") / scene.name))


@pytest.fixture(scope="module")
def rebuilt_objects(clean_scene: Scene) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per object id: its pybullet AABB (2, 3) and collision points (N, 3), rebuilt from
    ``scene.objects`` alone (pybullet's AABB is loose under rotation; the points are tight)."""
    client = connect_direct()
    try:
        rebuilt = {}
        for obj in clean_scene.objects:
            body = load_object(client, obj.urdf, obj.scale, obj.T_world_obj)
            rebuilt[obj.id] = (np.array(client.getAABB(body, -1)), collision_vertices(client, body))
        return rebuilt
    finally:
        client.disconnect()


def _labelled_points(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    points, pixels = scene.points_world(with_pixels=True)
    return points, scene.segmentation[pixels[:, 0], pixels[:, 1]]


def test_table_pixels_lie_on_the_table(clean_scene: Scene) -> None:
    points, labels = _labelled_points(clean_scene)
    table = points[labels == 0]
    assert len(table) > 0.5 * clean_scene.depth.size
    assert np.abs(table[:, 2] - clean_scene.table_z).max() < TABLE_TOLERANCE


def test_object_pixels_lie_inside_their_aabb(clean_scene: Scene, rebuilt_objects: dict) -> None:
    points, labels = _labelled_points(clean_scene)
    for obj in clean_scene.objects:
        lo, hi = rebuilt_objects[obj.id][0]
        mine = points[labels == obj.id]
        assert len(mine) > 0, f"object {obj.id} is not visible"
        outside = np.maximum(lo - AABB_MARGIN - mine, mine - hi - AABB_MARGIN).max(axis=1)
        assert outside.max() <= 0.0, f"object {obj.id} ({obj.urdf}) pixels leave its AABB"


def test_objects_rest_on_the_table_and_are_visible(clean_scene: Scene, rebuilt_objects: dict) -> None:
    counts = np.bincount(clean_scene.segmentation.ravel(), minlength=len(clean_scene.objects) + 1)
    assert [o.id for o in clean_scene.objects] == list(range(1, len(clean_scene.objects) + 1))
    assert set(np.unique(clean_scene.segmentation)) == set(range(len(clean_scene.objects) + 1))
    for obj in clean_scene.objects:
        heights = rebuilt_objects[obj.id][1][:, 2] - clean_scene.table_z
        assert heights.min() > -SUNK_TOLERANCE, f"object {obj.id} sank into the table"
        assert heights.min() < 0.15, f"object {obj.id} floats"  # on the table or on others
        assert heights.max() < 0.3
        assert counts[obj.id] >= SceneGenConfig().min_visible_pixels
        assert not is_held_out(obj.urdf)


def test_object_counts_per_kind(clean_scene: Scene) -> None:
    n = len(clean_scene.objects)
    kind = clean_scene.name.split("_")[0]
    low, high = {"single": (1, 1), "packed": (3, 6), "pile": (4, 8)}[kind]
    assert low <= n <= high


def test_rebuilt_world_renders_the_same_segmentation(clean_scene: Scene) -> None:
    """scene.objects (base link poses) alone rebuild the world the images were taken of."""
    config = next(c for c in CLEAN_CASES.values() if clean_scene.name.startswith(c.kind))
    client = connect_direct()
    try:
        add_table(client, config)
        bodies = {
            load_object(client, o.urdf, o.scale, o.T_world_obj): o.id for o in clean_scene.objects
        }
        _, depth, body_map = render(client, clean_scene.K, clean_scene.T_world_cam, config.camera, False)
    finally:
        client.disconnect()
    segmentation = np.zeros_like(clean_scene.segmentation)
    for body, object_id in bodies.items():
        segmentation[body_map == body] = object_id
    assert (segmentation == clean_scene.segmentation).mean() > 0.999
    close = np.abs(depth - clean_scene.depth) < 0.001  # stored depth is whole millimetres
    assert close.mean() > 0.999


def test_packed_objects_stand_apart() -> None:
    config = CLEAN_CASES["packed"]
    scene = generate_scene(config, seed=3, index=0)
    client = connect_direct()
    try:
        bodies = [load_object(client, o.urdf, o.scale, o.T_world_obj) for o in scene.objects]
        for i, a in enumerate(bodies):
            for b in bodies[i + 1 :]:
                assert not client.getClosestPoints(a, b, distance=0.0)
    finally:
        client.disconnect()


def test_base_link_pose_round_trips_objects_with_an_inertial_offset() -> None:
    """duck_vhacd and teddy_vhacd have <inertial><origin> offsets: the stored pose is the link's."""
    client = connect_direct()
    try:
        rng = np.random.default_rng(0)
        for urdf, scale in (("pybullet_data:duck_vhacd.urdf", 0.6), ("pybullet_data:teddy_vhacd.urdf", 0.59)):
            T = np.eye(4)
            T[:3, :3] = random_rotation(rng)
            T[:3, 3] = [0.4, -0.1, 0.3]
            body = load_object(client, urdf, scale, T)
            np.testing.assert_allclose(base_link_pose(client, body), T, atol=1e-6)
            com, _ = client.getBasePositionAndOrientation(body)
            assert np.linalg.norm(np.subtract(com, T[:3, 3])) > 0.01  # the COM frame differs
    finally:
        client.disconnect()


# --------------------------------------------------------------------------- camera model


def test_camera_pose_follows_azimuth_elevation_distance() -> None:
    camera = CameraConfig(azimuth_deg=30, elevation_deg=50, distance=0.8, target=(0.4, 0.1, 0.05))
    T = camera.pose(np.zeros(3))
    offset = T[:3, 3] - np.array([0.4, 0.1, 0.05])
    assert np.linalg.norm(offset) == pytest.approx(0.8)
    assert math.degrees(math.asin(offset[2] / 0.8)) == pytest.approx(50)
    assert math.degrees(math.atan2(offset[1], offset[0])) == pytest.approx(30)
    np.testing.assert_allclose(T[:3, 2], -offset / 0.8, atol=1e-12)  # OpenCV z looks at the target
    assert T[2, 1] < 0  # image y (down) points down in the world


def test_intrinsics_from_fov_and_focal() -> None:
    K = CameraConfig(fov_y_deg=60).intrinsics()
    assert K[1, 1] == pytest.approx(240 / math.tan(math.radians(30)))
    assert K[0, 0] == K[1, 1]
    assert (K[0, 2], K[1, 2]) == (319.5, 239.5)
    assert CameraConfig(focal_px=500).intrinsics()[0, 0] == 500


@pytest.mark.parametrize(
    "bad", [{"distance": 0}, {"elevation_deg": 90}, {"near": 2.0, "far": 1.0}, {"width": 0}]
)
def test_camera_config_rejects_bad_values(bad: dict[str, float]) -> None:
    field = next(iter(bad))
    with pytest.raises(ValueError, match=re.escape(f"CameraConfig.{field}")):
        CameraConfig(**bad)


def test_scene_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match=re.escape("SceneGenConfig.kind")):
        SceneGenConfig(kind="heap")
    with pytest.raises(ValueError, match=re.escape("SceneGenConfig.pile_count")):
        SceneGenConfig(pile_count=(5, 2))


def test_view_and_projection_matrices_match_opencv() -> None:
    """A camera-frame point goes through the GL matrices to the NDC of its OpenCV pixel."""
    camera = CameraConfig(azimuth_deg=20, elevation_deg=50)
    K = camera.intrinsics()
    K[0, 2] += 7.0  # an off-centre principal point must be honoured too
    T_world_cam = camera.pose([0.5, 0.0, 0.0])
    V = np.array(view_matrix(T_world_cam)).reshape(4, 4, order="F")
    P = np.array(projection_matrix(K, 640, 480, camera.near, camera.far)).reshape(4, 4, order="F")
    points = np.array([[0.5, 0.0, 0.0], [0.55, 0.1, 0.05], [0.3, -0.2, 0.0]])
    uv, z = world_to_pixels(points, K, T_world_cam)
    clip = (P @ V @ np.c_[points, np.ones(3)].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    from sim.scenegen import RENDER_SAMPLE_U, RENDER_SAMPLE_V

    np.testing.assert_allclose(ndc[:, 0], 2 * (uv[:, 0] + RENDER_SAMPLE_U) / 640 - 1, atol=1e-9)
    np.testing.assert_allclose(ndc[:, 1], 1 - 2 * (uv[:, 1] + RENDER_SAMPLE_V) / 480, atol=1e-9)
    # The depth buffer value (ndc z mapped to [0, 1]) converts back to the camera z.
    buffer = (ndc[:, 2] + 1) / 2
    np.testing.assert_allclose(depth_buffer_to_metric(buffer, camera.near, camera.far), z, rtol=1e-5)


def test_depth_buffer_conversion_hand_values() -> None:
    near, far = 0.1, 2.0
    z = depth_buffer_to_metric(np.array([0.0, 0.5, 1.0]), near, far)
    assert z[0] == pytest.approx(near)
    assert z[1] == pytest.approx(far * near / (far - (far - near) * 0.5))
    assert np.isnan(z[2])  # hit nothing


def test_rendered_sphere_lands_on_its_projected_pixel() -> None:
    """Checks the renderer's pixel-sampling convention to a fraction of a pixel."""
    config = SceneGenConfig(kind="single")
    camera = CameraConfig(azimuth_deg=70, distance=0.9)
    K, T_world_cam = camera.intrinsics(), camera.pose(config.workspace_center_3d)
    centre = np.array([0.55, 0.05, 0.2])
    client = connect_direct()
    try:
        sphere = client.createVisualShape(client.GEOM_SPHERE, radius=0.01)
        body = client.createMultiBody(0.0, -1, sphere, basePosition=centre.tolist())
        _, _, body_map = render(client, K, T_world_cam, camera, shadows=False)
    finally:
        client.disconnect()
    rows, cols = np.nonzero(body_map == body)
    uv, _ = world_to_pixels(centre[None], K, T_world_cam)
    assert len(rows) > 100
    assert abs(cols.mean() - uv[0, 0]) < 0.2
    assert abs(rows.mean() - uv[0, 1]) < 0.2


# --------------------------------------------------------------------------- noise and determinism


def test_same_seed_gives_identical_files(tmp_path: Path) -> None:
    config = SceneGenConfig(kind="pile")  # with the default sensor noise
    first = save_scene(generate_scene(config, seed=11, index=2), tmp_path / "a")
    second = save_scene(generate_scene(config, seed=11, index=2), tmp_path / "b")
    for name in SCENE_FILES:
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    other = save_scene(generate_scene(config, seed=12, index=2), tmp_path / "c")
    assert (first / DEPTH_PNG).read_bytes() != (other / DEPTH_PNG).read_bytes()


def test_noise_switch(tmp_path: Path) -> None:
    clean = generate_scene(SceneGenConfig(kind="single", noise=None), seed=5)
    noisy = generate_scene(SceneGenConfig(kind="single"), seed=5)
    # Same world and images, only the depth differs.
    assert np.array_equal(clean.rgb, noisy.rgb)
    assert np.array_equal(clean.segmentation, noisy.segmentation)
    assert np.isfinite(clean.depth).all()
    assert 0.9 < np.isfinite(noisy.depth).mean() < 1.0
    both = np.isfinite(noisy.depth)
    error = noisy.depth[both] - clean.depth[both]
    assert 0.0005 < np.median(np.abs(error)) < 0.005
    saved = load_scene(save_scene(noisy, tmp_path / "noisy"))
    assert saved.depth_scale == 1000.0
    np.testing.assert_array_equal(np.isfinite(saved.depth), both)


def test_no_held_out_objects_in_many_scenes() -> None:
    config = replace(SceneGenConfig(kind="pile", noise=None), named_object_fraction=0.0)
    for index in range(3):
        scene = generate_scene(config, seed=0, index=index)
        assert all("random_urdfs/" in o.urdf and not is_held_out(o.urdf) for o in scene.objects)


def test_saved_files_follow_the_format(tmp_path: Path) -> None:
    import cv2

    folder = save_scene(generate_scene(SceneGenConfig(kind="packed"), seed=1), tmp_path / "s")
    color = cv2.imread(str(folder / COLOR_PNG), cv2.IMREAD_UNCHANGED)
    depth = cv2.imread(str(folder / DEPTH_PNG), cv2.IMREAD_UNCHANGED)
    seg = cv2.imread(str(folder / SEGMENTATION_PNG), cv2.IMREAD_UNCHANGED)
    assert color.shape == (480, 640, 3) and color.dtype == np.uint8
    assert depth.shape == (480, 640) and depth.dtype == np.uint16
    assert seg.dtype == np.uint16
    valid = depth[depth > 0]
    assert 400 < valid.min() and valid.max() < 2000  # millimetres, camera ~0.7 m away


@pytest.mark.parametrize("kind", ["packed", "pile"])
def test_eval_rounds_place_vgn_five_objects_and_the_generator_keeps_its_ranges(kind: str) -> None:
    """`grasplab eval` overrides the object count (VGN: 5 per packed or pile round); the
    generator's own ranges, which `grasplab generate` and the shipped scenes use, stay."""
    from sim.evaluate import EvalConfig, scene_config

    config = scene_config(EvalConfig(kind=kind))
    for index in (0, 1):
        assert len(generate_scene(replace(config, noise=None), seed=0, index=index).objects) == 5
    assert (SceneGenConfig().packed_count, SceneGenConfig().pile_count) == ((3, 6), (4, 8))
    assert len(generate_scene(scene_config(EvalConfig(kind="single", objects_per_round=5)), seed=0).objects) == 1
