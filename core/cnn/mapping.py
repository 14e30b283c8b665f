"""Grasp rectangle on the image ↔ top-down grasp in the world.

A rectangle (``core.cnn.rectangles``) becomes a top-down two-finger grasp
(FORMATS.md grasp frame) like this:

1. **Top height** ``z_top``: the ``top_percentile`` of the world heights of the
   valid depth pixels inside the rectangle (the object's top under the fingers);
   ``table_z`` when none is valid.
2. The rectangle's centre and the two ends of its closing axis
   (centre ± w/2 along θ) are cast as camera rays onto the horizontal plane
   ``z = z_top``. The grasp centre is the centre's hit point, lowered by
   ``min(grasp_depth, (z_top − table_z) / 2)``; the closing direction (grasp y) is
   end 1 → end 2 in that plane; the approach (grasp z) is world −z.
3. **Opening** = the distance between the two ends on the plane (m), clipped into
   the gripper's ``[min_width, max_width]``; **finger size** = the same for the
   ends of the height axis (m). The unclipped opening is kept as ``opening_m``.

The inverse (:func:`grasps_to_rectangles`) projects the grasp centre raised back to
its plane and the ends of both axes onto the image. For a camera looking straight
down both directions are exact; for an oblique camera they agree up to the
perspective of a small rectangle (tests bound it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.cnn.rectangles import Rectangles
from core.grasps import GripperSpec
from core.scene import Scene, world_to_pixels

# Sample grid inside a rectangle for the top height: along × across.
TOP_SAMPLES = (9, 5)


@dataclass(frozen=True)
class MappingConfig:
    """How a rectangle becomes a grasp.

    Attributes:
        gripper: the hand; its width range clips the opening (the Panda: 0-80 mm).
        grasp_depth: the grasp centre lies this far below the top height, m (at most
            half the top's height above the table). 2 cm: the Panda's pads grip
            below the rim, not on it.
        top_percentile: percentile of the heights inside the rectangle taken as the
            top (robust to a few flying pixels), in [0, 100].
    """

    gripper: GripperSpec = field(default_factory=GripperSpec.panda)
    grasp_depth: float = 0.02
    top_percentile: float = 90.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.grasp_depth) and self.grasp_depth >= 0):
            raise ValueError(f"MappingConfig.grasp_depth: expected >= 0 m, got {self.grasp_depth}")
        if not 0.0 <= self.top_percentile <= 100.0:
            raise ValueError(f"MappingConfig.top_percentile: expected [0, 100], got {self.top_percentile}")


@dataclass(frozen=True, eq=False)
class MappedGrasps:
    """Rectangles as top-down grasps (world frame).

    Attributes:
        T_world_grasp: (N, 4, 4) grasp poses.
        width: (N,) gripper opening, clipped into the gripper's range, m.
        opening_m: (N,) the rectangle's width on the top plane before clipping, m.
        finger_m: (N,) the rectangle's height on the top plane (finger size), m.
        z_top: (N,) top height under the rectangle (the plane the rectangle lies in), m.
        contacts_world: (N, 2, 3) ends of the closing axis at the grasp height, m.
        contacts_px: (N, 2, 2) ends of the closing axis on the image (u, v), px.
    """

    T_world_grasp: npt.NDArray[np.float64]
    width: npt.NDArray[np.float64]
    opening_m: npt.NDArray[np.float64]
    finger_m: npt.NDArray[np.float64]
    z_top: npt.NDArray[np.float64]
    contacts_world: npt.NDArray[np.float64]
    contacts_px: npt.NDArray[np.float64]


def _rays_to_plane(scene: Scene, uv: npt.NDArray[np.float64], z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(..., 3) world points where the camera rays of pixels (..., 2) meet the planes z (...)."""
    K_inv = np.linalg.inv(scene.K)
    R, origin = scene.T_world_cam[:3, :3], scene.T_world_cam[:3, 3]
    pix = np.concatenate([uv, np.ones((*uv.shape[:-1], 1))], axis=-1)
    rays = np.einsum("ij,...j->...i", R @ K_inv, pix)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z - origin[2]) / rays[..., 2]
    return origin + t[..., None] * rays


def top_heights(scene: Scene, rectangles: Rectangles, percentile: float = 90.0) -> npt.NDArray[np.float64]:
    """(N,) the ``percentile`` of world z over the valid depth pixels inside each rectangle, m."""
    n = len(rectangles)
    if n == 0:
        return np.zeros(0)
    along = np.linspace(-0.5, 0.5, TOP_SAMPLES[0])
    across = np.linspace(-0.5, 0.5, TOP_SAMPLES[1])
    a, b = np.meshgrid(along, across, indexing="ij")
    cos, sin = np.cos(rectangles.angle)[:, None], np.sin(rectangles.angle)[:, None]
    da = a.reshape(1, -1) * rectangles.width[:, None]
    db = b.reshape(1, -1) * rectangles.height[:, None]
    u = rectangles.centre[:, :1] + da * cos - db * sin
    v = rectangles.centre[:, 1:] + da * sin + db * cos
    H, W = scene.shape
    cols = np.clip(np.rint(u).astype(np.intp), 0, W - 1)
    rows = np.clip(np.rint(v).astype(np.intp), 0, H - 1)
    inside = (u >= -0.5) & (u < W - 0.5) & (v >= -0.5) & (v < H - 0.5)
    depth = scene.depth[rows, cols].astype(np.float64)
    ok = inside & np.isfinite(depth) & (depth > 0)
    points = scene.pixels_to_world(np.stack([u.ravel(), v.ravel()], axis=1), depth.ravel())
    z = np.where(ok, points[:, 2].reshape(n, -1), np.nan)
    return np.maximum(_row_percentile(z, percentile, scene.table_z), scene.table_z)


def _row_percentile(values: npt.NDArray[np.float64], percentile: float, empty: float) -> npt.NDArray[np.float64]:
    """(N,) per-row ``percentile`` of (N, M) values ignoring NaN (linear, as ``np.nanpercentile``); ``empty`` for all-NaN rows.

    One sort for all rows instead of ``nanpercentile``'s per-row loop.
    """
    ordered = np.sort(values, axis=1)  # NaN sorts last
    count = np.sum(np.isfinite(values), axis=1)
    position = np.maximum(count - 1, 0) * (percentile / 100.0)
    low = np.floor(position).astype(np.intp)
    high = np.minimum(low + 1, np.maximum(count - 1, 0))
    rows = np.arange(values.shape[0])
    a, b = ordered[rows, low], ordered[rows, high]
    out = a + (b - a) * (position - low)
    return np.where(count > 0, out, empty)


def rectangles_to_grasps(scene: Scene, rectangles: Rectangles, config: MappingConfig | None = None) -> MappedGrasps:
    """Top-down grasps of image rectangles (see the module docstring).

    Args:
        scene: the scene the rectangles are drawn on (K, T_world_cam, depth, table_z).
        rectangles: N rectangles in the scene's image pixels.
        config: the mapping's settings.
    """
    config = config or MappingConfig()
    n = len(rectangles)
    z_top = top_heights(scene, rectangles, config.top_percentile)
    along = np.stack([np.cos(rectangles.angle), np.sin(rectangles.angle)], axis=1)
    across = np.stack([-np.sin(rectangles.angle), np.cos(rectangles.angle)], axis=1)
    c = rectangles.centre
    ends_px = np.stack([c - along * rectangles.width[:, None] / 2, c + along * rectangles.width[:, None] / 2], axis=1)
    sides_px = np.stack([c - across * rectangles.height[:, None] / 2, c + across * rectangles.height[:, None] / 2], axis=1)
    centre_w = _rays_to_plane(scene, c, z_top)
    ends_w = _rays_to_plane(scene, ends_px, np.repeat(z_top[:, None], 2, axis=1))
    sides_w = _rays_to_plane(scene, sides_px, np.repeat(z_top[:, None], 2, axis=1))
    opening = np.linalg.norm(ends_w[:, 1] - ends_w[:, 0], axis=1)
    finger = np.linalg.norm(sides_w[:, 1] - sides_w[:, 0], axis=1)
    y = ends_w[:, 1] - ends_w[:, 0]
    y[:, 2] = 0.0
    norm = np.linalg.norm(y, axis=1, keepdims=True)
    degenerate = norm[:, 0] < 1e-9
    y = np.divide(y, norm, out=np.zeros_like(y), where=~degenerate[:, None])
    if degenerate.any():  # a zero-width rectangle: take the image direction on the table plane
        probe = _rays_to_plane(scene, c[degenerate] + along[degenerate], z_top[degenerate]) - centre_w[degenerate]
        probe[:, 2] = 0.0
        y[degenerate] = probe / np.maximum(np.linalg.norm(probe, axis=1, keepdims=True), 1e-12)
    z_axis = np.broadcast_to(np.array([0.0, 0.0, -1.0]), (n, 3))
    x_axis = np.cross(y, z_axis)
    lower = np.minimum(config.grasp_depth, 0.5 * (z_top - scene.table_z))
    T = np.zeros((n, 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2] = x_axis, y, z_axis
    T[:, :3, 3] = centre_w - lower[:, None] * np.array([0.0, 0.0, 1.0])
    T[:, 3, 3] = 1.0
    width = np.clip(opening, config.gripper.min_width, config.gripper.max_width)
    half = 0.5 * width[:, None] * y
    contacts = np.stack([T[:, :3, 3] - half, T[:, :3, 3] + half], axis=1)
    return MappedGrasps(T, width, opening, finger, z_top, contacts, ends_px)


def grasps_to_rectangles(
    scene: Scene,
    T_world_grasp: npt.ArrayLike,
    opening_m: npt.ArrayLike,
    finger_m: npt.ArrayLike,
    z_plane: npt.ArrayLike,
) -> Rectangles:
    """Image rectangles of top-down grasps: the axes laid on the plane ``z_plane`` and projected.

    Args:
        scene: gives K and T_world_cam.
        T_world_grasp: (N, 4, 4) grasp poses (grasp y = closing direction).
        opening_m: (N,) rectangle width on the plane, m.
        finger_m: (N,) rectangle height on the plane, m.
        z_plane: (N,) height of the plane the rectangle lies in, m.
    """
    T = np.asarray(T_world_grasp, dtype=np.float64).reshape(-1, 4, 4)
    opening = np.asarray(opening_m, dtype=np.float64).reshape(-1)
    finger = np.asarray(finger_m, dtype=np.float64).reshape(-1)
    plane = np.asarray(z_plane, dtype=np.float64).reshape(-1)
    centre = T[:, :3, 3].copy()
    centre[:, 2] = plane
    y = T[:, :3, 1].copy()
    y[:, 2] = 0.0
    y /= np.maximum(np.linalg.norm(y, axis=1, keepdims=True), 1e-12)
    x = np.cross(y, np.array([0.0, 0.0, -1.0]))
    points = np.concatenate(
        [
            centre,
            centre - y * opening[:, None] / 2,
            centre + y * opening[:, None] / 2,
            centre - x * finger[:, None] / 2,
            centre + x * finger[:, None] / 2,
        ]
    )
    uv, _ = world_to_pixels(points, scene.K, scene.T_world_cam)
    c, e1, e2, s1, s2 = np.split(uv, 5)
    axis = e2 - e1
    return Rectangles(
        c,
        np.arctan2(axis[:, 1], axis[:, 0]),
        np.linalg.norm(axis, axis=1),
        np.linalg.norm(s2 - s1, axis=1),
    )
