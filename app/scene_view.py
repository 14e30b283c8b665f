"""Drawing a Scene into a viser scene: point cloud, table plane and camera frustum."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
import viser

from app.convert import pose_of
from core.scene import Scene

SCENE_ROOT = "/scene"
CLOUD_NODE = f"{SCENE_ROOT}/cloud"
TABLE_NODE = f"{SCENE_ROOT}/table"
CAMERA_NODE = f"{SCENE_ROOT}/camera"
ROBOT_NODE = f"{SCENE_ROOT}/robot_base"


@dataclass(frozen=True)
class ViewStyle:
    """How the scene is drawn. Sizes in metres."""

    max_points: int = 150_000  # decimation cap for the browser (VISER_NOTES: 300k ≈ 0.35 s/frame here)
    point_size: float = 0.0025
    table_extent: float = 1.2
    table_cell: float = 0.05
    frustum_scale: float = 0.08
    frustum_image_side: int = 320  # px, the frustum's image is downsized to this width
    object_margin: float = 0.005  # m above the table: a point counts as an object's without a segmentation
    view_fov: float = 1.0  # rad, the vertical field of view assumed when the browser has not reported its own
    min_view_distance: float = 0.12  # m
    view_elevation_deg: tuple[float, float] = (35.0, 65.0)  # framing views stay within these elevations
    selection_view_distance: float = 0.25  # m, "Frame selection"


def grid_stride(height: int, width: int, max_points: int) -> int:
    """The smallest pixel stride s such that an (H/s) x (W/s) grid holds at most max_points."""
    return max(1, int(np.ceil(np.sqrt(height * width / max(1, max_points)))))


def cloud_arrays(scene: Scene, depth: npt.NDArray[np.float32], max_points: int):
    """World points (N, 3) float32 and their RGB colours (N, 3) uint8 for a depth map.

    The cloud is decimated on a regular pixel grid (deterministic, no stripes) so that at
    most about ``max_points`` valid points remain.
    """
    stride = grid_stride(*depth.shape, max_points)
    sparse = np.full_like(depth, np.nan)
    sparse[::stride, ::stride] = depth[::stride, ::stride]
    points, pixels = scene.points_world(depth=sparse, with_pixels=True)
    colors = scene.rgb[pixels[:, 0], pixels[:, 1]]
    return points.astype(np.float32), colors


def depth_false_colour(depth: npt.NDArray[np.float32]) -> npt.NDArray[np.uint8]:
    """(H, W, 3) uint8 false-colour image of a depth map; invalid pixels are black."""
    valid = np.isfinite(depth)
    out = np.zeros((*depth.shape, 3), dtype=np.uint8)
    if not valid.any():
        return out
    lo, hi = np.percentile(depth[valid], [1, 99])
    scaled = np.clip((np.nan_to_num(depth, nan=hi) - lo) / max(hi - lo, 1e-6), 0, 1)
    coloured = cv2.applyColorMap((255 * (1 - scaled)).astype(np.uint8), cv2.COLORMAP_TURBO)
    out[valid] = cv2.cvtColor(coloured, cv2.COLOR_BGR2RGB)[valid]
    return out


def draw_scene(
    scene_api: viser.SceneApi, scene: Scene, depth: npt.NDArray[np.float32], style: ViewStyle,
    show_frustum: bool = False,
) -> viser.CameraFrustumHandle:
    """Add (or replace) the scene's nodes: cloud, table plane, camera frustum (hidden unless
    ``show_frustum``) and robot base. Returns the frustum's handle, to toggle it."""
    points, colors = cloud_arrays(scene, depth, style.max_points)
    scene_api.add_point_cloud(
        CLOUD_NODE, points=points, colors=colors, point_size=style.point_size,
        precision="float32", point_shape="square",
    )
    centre = points.mean(axis=0) if len(points) else np.zeros(3)
    scene_api.add_grid(
        TABLE_NODE, width=style.table_extent, height=style.table_extent, plane="xy",
        cell_size=style.table_cell, section_size=4 * style.table_cell,
        position=(float(centre[0]), float(centre[1]), scene.table_z),
        plane_color=(235, 235, 230), plane_opacity=0.35,
    )
    height, width = scene.shape
    fov = 2.0 * np.arctan2(height / 2.0, scene.K[1, 1])
    image = cv2.resize(
        scene.rgb, (style.frustum_image_side, int(style.frustum_image_side * height / width)),
        interpolation=cv2.INTER_AREA,
    )
    wxyz, position = pose_of(scene.T_world_cam)
    frustum = scene_api.add_camera_frustum(
        CAMERA_NODE, fov=float(fov), aspect=width / height, scale=style.frustum_scale,
        image=image, wxyz=wxyz, position=position, color=(60, 60, 200), thickness=0.002, cast_shadow=False,
        receive_shadow=False, visible=show_frustum,
    )
    wxyz, position = pose_of(scene.T_world_robot)
    scene_api.add_frame(ROBOT_NODE, axes_length=0.1, axes_radius=0.004, wxyz=wxyz, position=position)
    return frustum


def object_points(scene: Scene, style: ViewStyle = ViewStyle()) -> npt.NDArray[np.float64]:
    """(M, 3) world points of the objects: segmented pixels (id > 0), or, without a
    segmentation, the points more than ``style.object_margin`` above the table. Falls back
    to every point when neither gives any."""
    points, pixels = scene.points_world(with_pixels=True)
    if scene.segmentation is not None:
        on_object = scene.segmentation[pixels[:, 0], pixels[:, 1]] > 0
    else:
        on_object = points[:, 2] > scene.table_z + style.object_margin
    return points[on_object] if on_object.any() else points


def framing_view(
    target: npt.NDArray[np.float64], radius: float, towards: npt.NDArray[np.float64], style: ViewStyle = ViewStyle(),
    distance: float | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(position, look_at) of a camera that sees a sphere (``target``, ``radius`` m) whole,
    looking from the direction ``towards`` (e.g. the sensor), its elevation kept within
    ``style.view_elevation_deg``."""
    direction = np.asarray(towards, dtype=np.float64)
    horizontal = float(np.hypot(direction[0], direction[1]))
    azimuth = float(np.arctan2(direction[1], direction[0])) if horizontal > 1e-9 else 0.0
    elevation = float(np.degrees(np.arctan2(direction[2], horizontal)))
    lo, hi = style.view_elevation_deg
    elevation = np.deg2rad(min(hi, max(lo, elevation)))
    if distance is None:
        distance = max(style.min_view_distance, 1.3 * radius / np.tan(style.view_fov / 2.0))
    offset = distance * np.array(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
    )
    target = np.asarray(target, dtype=np.float64)
    return target + offset, target


def view_camera(
    scene: Scene, style: ViewStyle = ViewStyle()
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The first view: (position, look_at) framing the objects, from the side the sensor saw them."""
    points = object_points(scene, style)
    if len(points) == 0:
        target, radius = scene.T_world_cam[:3, 3] + scene.T_world_cam[:3, 2] * 0.5, 0.2
    else:
        lo, hi = np.percentile(points, [2, 98], axis=0)
        target, radius = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo) / 2.0)
    return framing_view(target, radius, scene.T_world_cam[:3, 3] - target, style)
