"""Sim test fixtures: worlds on synthetic scenes, and a pybullet depth renderer."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from core.scene import Scene, SceneObject
from core.transforms import look_at, make_transform
from sim.trace import SimTrace
from sim.world import World, build_world
from tests.utils import box_scene, small_K

BOX = 0.05  # m, side of pybullet_data's cube_small.urdf
TOP_DOWN = np.diag([1.0, -1.0, -1.0])  # grasp x = world x, closing y = world -y, approach z = world -z
NEAR, FAR = 0.05, 3.0  # m, renderer clip planes


def top_down_grasp(x: float, y: float, z: float) -> np.ndarray:
    """(4, 4) a top-down grasp with its centre at (x, y, z), closing along world y."""
    return make_transform(TOP_DOWN, [x, y, z])


def floating_box_trace() -> SimTrace:
    """The recorded trace of a floating-gripper grasp across the 5 cm cube, 1 cm open on each side."""
    from sim.execute import execute_grasp

    with build_world(box_scene()) as world:
        trace = execute_grasp(world, top_down_grasp(0.0, 0.0, BOX / 2), BOX + 0.02, mode="floating", record=True).trace
    assert trace is not None
    return trace


@pytest.fixture(scope="module")
def box_world() -> Iterator[World]:
    """The 5 cm cube scene of tests.utils, with its exact object (shared by a module)."""
    world = build_world(box_scene())
    try:
        yield world
    finally:
        world.close()


def render_scene(
    objects: list[SceneObject], name: str = "rendered", width: int = 320, height: int = 240, focal: float = 300.0
) -> Scene:
    """Render a noise-free Scene of URDF objects on a table, from a camera 0.6 m above.

    The depth and segmentation come from pybullet's renderer (ids = ``SceneObject.id``).
    """

    K = small_K(width, height, focal)
    T_world_cam = look_at([0.0, 0.02, 0.6], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
    truth = Scene(
        name=name,
        rgb=np.zeros((height, width, 3), np.uint8),
        depth=np.ones((height, width), np.float32),
        K=K,
        T_world_cam=T_world_cam,
        objects=tuple(objects),
    )
    world = build_world(truth)
    client = world.client
    try:
        eye = T_world_cam[:3, 3]
        view = client.computeViewMatrix(
            eye.tolist(), (eye + T_world_cam[:3, 2]).tolist(), (-T_world_cam[:3, 1]).tolist()
        )
        fov = float(np.degrees(2 * np.arctan(height / 2 / focal)))
        projection = client.computeProjectionMatrixFOV(fov, width / height, NEAR, FAR)
        _, _, rgba, depth_buffer, seg = client.getCameraImage(
            width, height, view, projection, renderer=client.ER_TINY_RENDERER
        )
        depth_buffer = np.asarray(depth_buffer, dtype=np.float64).reshape(height, width)
        depth = FAR * NEAR / (FAR - (FAR - NEAR) * depth_buffer)
        seg = np.asarray(seg, dtype=np.int64).reshape(height, width)
        segmentation = np.zeros((height, width), np.int32)
        for obj in world.objects:
            segmentation[seg == obj.body] = obj.id
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3]
    finally:
        world.close()
    return Scene(
        name=name,
        rgb=np.ascontiguousarray(rgb),
        depth=depth.astype(np.float32),
        K=K,
        T_world_cam=T_world_cam,
        segmentation=segmentation,
        objects=tuple(objects),
        T_world_robot=make_transform(t=[-0.5, 0.0, 0.0]),
    )


