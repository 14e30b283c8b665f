"""The near-field view of seed 004: a depth camera on the Panda hand, rendered at the pregrasp pose.

Seed 004 mounts a small stereo pair on the gripper (§3.1: 30 mm baseline, about 90° field
of view, 640 × 480, nothing closer than 10 cm) and adjusts the grasp on its point cloud
just before grasping. Here a pybullet camera rides on the hand: its optical axis is the
approach direction (grasp +z), its image x and y are the grasp x and y (OpenCV axes: the
grasp frame's x = y × z is exactly OpenCV's), and it sits ``offset`` from the grasp origin
in the grasp frame — beside the palm, at the flange. The depth is rendered with pybullet's
tiny renderer in the world's initial state (the robot parked, so the hand does not see
itself) and then degraded by the shipped noise model (``core.sensor_noise``) with the
seed's baseline and minimum range.

:func:`adjust_near_field` renders that view at a grasp's pregrasp and runs the seed's
adjustment (``core.planners.adjust``) on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from core.grasps import GripperSpec
from core.planners.adjust import AdjustConfig, AdjustmentResult, adjust_grasp
from core.scene import cam_to_world, pixels_to_cam
from core.sensor_noise import SensorNoiseConfig, apply_sensor_noise
from core.transforms import make_transform
from sim.execute import ExecuteConfig
from sim.robot import TCP_OFFSET
from sim.scenegen import CameraConfig, render
from sim.world import World

# Seed 004 §3.1: "The stereo baseline is 30 mm, the minimum object distance is 10 cm, and
# images are collected at VGA (640 x 480) resolution", field of view "approximately 90 degrees".
HAND_STEREO_BASELINE = 0.03  # m
HAND_MIN_RANGE = 0.10  # m
HAND_FOV_DEG = 90.0  # degrees, horizontal
HAND_CAMERA_NOISE = SensorNoiseConfig(baseline=HAND_STEREO_BASELINE, min_range=HAND_MIN_RANGE, max_range=1.5)


@dataclass(frozen=True)
class HandCameraConfig:
    """The camera on the hand.

    Attributes:
        width: image width, px (seed 004: 640).
        height: image height, px (seed 004: 480).
        fov_x_deg: horizontal field of view, degrees (seed 004: about 90°).
        offset: (3,) camera centre in the grasp frame, m: beside the palm (x = 5 cm, outside
            the Panda's ±32 mm housing) at the flange (z = −TCP_OFFSET).
        near: near clipping distance, m.
        far: far clipping distance, m.
        noise: sensor noise (seed 004's baseline and minimum range), or None for clean depth.
    """

    width: int = 640
    height: int = 480
    fov_x_deg: float = HAND_FOV_DEG
    offset: tuple[float, float, float] = (0.05, 0.0, -TCP_OFFSET)
    near: float = 0.01
    far: float = 1.5
    noise: SensorNoiseConfig | None = field(default_factory=lambda: HAND_CAMERA_NOISE)

    def __post_init__(self) -> None:
        if self.width < 8 or self.height < 8:
            raise ValueError(f"HandCameraConfig.width/height: expected at least 8 px, got {self.width}x{self.height}")
        if not 0 < self.fov_x_deg < 170:
            raise ValueError(f"HandCameraConfig.fov_x_deg: expected (0, 170), got {self.fov_x_deg}")
        if len(self.offset) != 3 or not all(math.isfinite(v) for v in self.offset):
            raise ValueError(f"HandCameraConfig.offset: expected 3 finite numbers, got {self.offset!r}")
        if not 0 < self.near < self.far:
            raise ValueError(f"HandCameraConfig.near/far: expected 0 < near < far, got {self.near}, {self.far}")

    def intrinsics(self) -> npt.NDArray[np.float64]:
        """(3, 3) K with fx = fy from the horizontal field of view, principal point at the centre."""
        focal = 0.5 * self.width / math.tan(math.radians(self.fov_x_deg) / 2.0)
        return np.array([[focal, 0.0, self.width / 2.0 - 0.5], [0.0, focal, self.height / 2.0 - 0.5], [0.0, 0.0, 1.0]])

    @property
    def T_grasp_cam(self) -> npt.NDArray[np.float64]:
        """(4, 4) the camera in the grasp frame (same axes, translated by ``offset``)."""
        return make_transform(t=self.offset)


@dataclass(frozen=True)
class NearFieldView:
    """One rendered near-field capture.

    Attributes:
        depth: (H, W) float32 depth along the camera z, m, NaN invalid.
        K: (3, 3) intrinsics.
        T_world_cam: (4, 4) camera pose (OpenCV axes).
        points_world: (N, 3) the valid pixels back-projected to the world, m.
    """

    depth: npt.NDArray[np.float32]
    K: npt.NDArray[np.float64]
    T_world_cam: npt.NDArray[np.float64]
    points_world: npt.NDArray[np.float64]


def pregrasp_pose(T_world_grasp: npt.ArrayLike, distance: float = ExecuteConfig().pregrasp_distance) -> npt.NDArray[np.float64]:
    """(4, 4) the grasp frame ``distance`` m back along its approach axis (the execution's pregrasp)."""
    return np.asarray(T_world_grasp, dtype=np.float64) @ make_transform(t=[0.0, 0.0, -distance])


def render_near_field(
    world: World,
    T_world_pregrasp: npt.ArrayLike,
    camera: HandCameraConfig | None = None,
    seed: int | np.random.Generator | None = 0,
    mode: str = "floating",
) -> NearFieldView:
    """Render the hand camera's depth with the hand at ``T_world_pregrasp`` (the world's initial state).

    Args:
        world: the sim world (its objects are where a trial starts; the robot stays parked).
        T_world_pregrasp: (4, 4) the grasp frame at the pregrasp.
        camera: the camera (defaults: the seed's figures).
        seed: seed of the sensor noise.
        mode: the robot whose trial state is restored first ("floating" or "arm").

    Returns:
        NearFieldView.
    """
    camera = HandCameraConfig() if camera is None else camera
    world.begin_trial(mode)  # initial object poses, every robot parked far below the world
    K = camera.intrinsics()
    T_world_cam = np.asarray(T_world_pregrasp, dtype=np.float64) @ camera.T_grasp_cam
    render_camera = CameraConfig(width=camera.width, height=camera.height, near=camera.near, far=camera.far)
    _, depth, _ = render(world.client, K, T_world_cam, render_camera, shadows=False)
    if camera.noise is not None:
        depth = apply_sensor_noise(depth, K[0, 0], camera.noise, seed)
    rows, cols = np.nonzero(np.isfinite(depth))
    uv = np.stack([cols, rows], axis=1).astype(np.float64)
    points = cam_to_world(pixels_to_cam(uv, depth[rows, cols].astype(np.float64), K), T_world_cam)
    return NearFieldView(depth=depth, K=K, T_world_cam=T_world_cam, points_world=points)


def adjust_near_field(
    world: World,
    T_world_grasp: npt.ArrayLike,
    width: float,
    search: str = "local",
    gripper: GripperSpec | None = None,
    config: AdjustConfig | None = None,
    camera: HandCameraConfig | None = None,
    seed: int = 0,
    pregrasp_distance: float = ExecuteConfig().pregrasp_distance,
    mode: str = "floating",
) -> tuple[AdjustmentResult, NearFieldView]:
    """Seed 004 in simulation: render the hand camera at the grasp's pregrasp, adjust on that view.

    ``T_world_grasp`` is where the hand actually goes (with any execution error in it):
    the view is taken from there, so the adjustment sees the object where it really is
    relative to the hand.

    Args:
        world: the sim world.
        T_world_grasp: (4, 4) the grasp the hand is about to run.
        width: its opening, m.
        search: ``local`` or ``global``.
        gripper: the two-finger gripper of the box model (the Panda hand by default).
        config: adjustment settings (its ``search`` is replaced by ``search``).
        camera: the hand camera.
        seed: seed of the view's sensor noise.
        pregrasp_distance: the view is taken this far back along the approach, m.
        mode: the robot whose trial state is restored before rendering.

    Returns:
        (the AdjustmentResult — ``no_points`` with its reason when the view is empty —, the view).
    """
    gripper = GripperSpec.panda() if gripper is None else gripper
    config = replace(AdjustConfig() if config is None else config, search=search)
    view = render_near_field(world, pregrasp_pose(T_world_grasp, pregrasp_distance), camera, seed, mode)
    result = adjust_grasp(view.points_world, world.scene.table_z, T_world_grasp, width, gripper, config, "near-field view")
    return result, view


VIEWS = ("near", "head")


def adjust_before_run(
    world: World,
    T_world_grasp: npt.ArrayLike,
    width: float,
    search: str,
    view: str = "near",
    mode: str = "floating",
    seed: int = 0,
    camera: HandCameraConfig | None = None,
) -> tuple[npt.NDArray[np.float64], float, dict[str, object]]:
    """Adjust a grasp just before running it: on the near-field view, or on the scene's own cloud.

    Args:
        world: the sim world of the scene.
        T_world_grasp: (4, 4) the grasp to run.
        width: its opening, m.
        search: ``local`` or ``global``.
        view: ``near`` (the hand camera at the pregrasp) or ``head`` (the scene's cloud).
        mode: the robot the trial will use ("floating" or "arm").
        seed: seed of the near-field view's noise.
        camera: the hand camera (near view only).

    Returns:
        (the pose to run, its opening, a JSON-ready summary: view, status, reason, costs, terms).
    """
    if view not in VIEWS:
        raise ValueError(f"view: expected one of {VIEWS}, got {view!r}")
    if view == "near":
        result, _ = adjust_near_field(world, T_world_grasp, width, search, camera=camera, seed=seed, mode=mode)
    else:
        scene = world.scene
        result = adjust_grasp(
            scene.points_world(), scene.table_z, T_world_grasp, width, GripperSpec.panda(),
            AdjustConfig(search=search), f"scene {scene.name!r}",
        )
    summary = {key: value for key, value in result.to_dict().items() if key not in ("path", "T_initial")}
    return result.T_adjusted, float(result.width), {"view": view, "search": search, **summary}


def adjusted_attempt(
    world: World,
    T_planned: npt.ArrayLike,
    width: float,
    T_grasp_error: npt.ArrayLike | None,
    search: str,
    view: str = "near",
    mode: str = "floating",
    seed: int = 0,
    camera: HandCameraConfig | None = None,
) -> tuple[npt.NDArray[np.float64], float, dict[str, object]]:
    """The pose an attempt runs when the grasp is adjusted and the execution errs by ``T_grasp_error``.

    - ``near``: the hand goes to the planned pose with the error in it, looks from its
      pregrasp there, and runs the adjustment found on that view (seed 004: the near-field
      view sees the object where it is relative to the hand, so it can undo the error);
    - ``head``: the adjustment on the scene's cloud moves the planned pose, then the
      execution error applies to the adjusted one (the head camera cannot see the error).

    Args:
        world: the sim world of the scene.
        T_planned: (4, 4) the planned grasp.
        width: its opening, m.
        T_grasp_error: (4, 4) the execution error in the grasp frame (``Perturbation.T_grasp_perturbed``),
            or None for none.
        search: ``local`` or ``global``.
        view: ``near`` or ``head``.
        mode: the robot of the trial.
        seed: seed of the near-field view's noise.
        camera: the hand camera (near view only).

    Returns:
        (the pose to run, its opening, the summary of :func:`adjust_before_run`, with
        ``shift_mm``: how far the adjustment moved the grasp).
    """
    T_planned = np.asarray(T_planned, dtype=np.float64)
    T_error = np.eye(4) if T_grasp_error is None else np.asarray(T_grasp_error, dtype=np.float64)
    if view == "near":
        T_start = T_planned @ T_error
        T_run, width_run, summary = adjust_before_run(world, T_start, width, search, view, mode, seed, camera)
    else:
        T_start = T_planned
        T_adjusted, width_run, summary = adjust_before_run(world, T_planned, width, search, view, mode, seed, camera)
        T_run = T_adjusted @ T_error
    summary["shift_mm"] = round(1000.0 * float(np.linalg.norm(np.asarray(summary["T_adjusted"])[:3, 3] - T_start[:3, 3])), 3)
    return T_run, width_run, summary
