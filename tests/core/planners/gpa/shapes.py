"""Ray-cast RGB-D scenes of boxes, balls and upright cylinders on a table (exact depth).

Seen obliquely from (0, -0.35, 0.55), so side walls are visible, like the shipped
scenes' 55-degree camera. Each primitive gets segmentation id 1, 2, ... in order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.scene import Scene
from core.transforms import look_at, make_transform
from tests.core.synthetic import camera_K


@dataclass(frozen=True)
class Ball:
    """A ball of ``radius`` m resting on the table at (x, y)."""

    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Cuboid:
    """An axis-aligned box standing on the table, centre (x, y), size (sx, sy, sz) m."""

    x: float
    y: float
    size: tuple[float, float, float]


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder on the table at (x, y)."""

    x: float
    y: float
    radius: float
    height: float


def _hit_box(origin, rays, shape: Cuboid) -> np.ndarray:
    lo = np.array([shape.x - shape.size[0] / 2, shape.y - shape.size[1] / 2, 0.0])
    hi = np.array([shape.x + shape.size[0] / 2, shape.y + shape.size[1] / 2, shape.size[2]])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - origin) / rays, (hi - origin) / rays
    near = np.nanmax(np.minimum(t1, t2), axis=-1)
    far = np.nanmin(np.maximum(t1, t2), axis=-1)
    return np.where((near <= far) & (near > 0), near, np.inf)


def _hit_ball(origin, rays, shape: Ball) -> np.ndarray:
    centre = np.array([shape.x, shape.y, shape.radius])
    oc = origin - centre
    a = np.einsum("...i,...i->...", rays, rays)
    b = 2 * np.einsum("...i,i->...", rays, oc)
    c = oc @ oc - shape.radius**2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _hit_cylinder(origin, rays, shape: Cylinder) -> np.ndarray:
    o = origin[:2] - np.array([shape.x, shape.y])
    d = rays[..., :2]
    a = np.einsum("...i,...i->...", d, d)
    b = 2 * np.einsum("...i,i->...", d, o)
    c = o @ o - shape.radius**2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-b - np.sqrt(disc)) / (2 * a)
        z_side = origin[2] + t_side * rays[..., 2]
        side = np.where((disc >= 0) & (t_side > 0) & (z_side >= 0) & (z_side <= shape.height), t_side, np.inf)
        t_top = (shape.height - origin[2]) / rays[..., 2]
    top_xy = origin[:2] + t_top[..., None] * rays[..., :2] - np.array([shape.x, shape.y])
    top = np.where((t_top > 0) & (np.einsum("...i,...i->...", top_xy, top_xy) <= shape.radius**2), t_top, np.inf)
    return np.minimum(side, top)


def render_shapes(shapes: tuple, width: int = 480, height: int = 360, focal: float = 450.0,
                  eye: tuple[float, float, float] = (0.0, -0.35, 0.55), name: str = "shapes") -> Scene:
    """A noise-free scene of the shapes (ids 1..n), camera looking at the origin."""
    T_world_cam = look_at(eye, (0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0))
    K = camera_K(width, height, focal)
    rows, cols = np.mgrid[0:height, 0:width]
    rays_cam = np.stack([(cols - K[0, 2]) / K[0, 0], (rows - K[1, 2]) / K[1, 1], np.ones((height, width))], -1)
    rays = rays_cam @ T_world_cam[:3, :3].T
    origin = T_world_cam[:3, 3]
    with np.errstate(divide="ignore"):
        best = np.where(rays[..., 2] < 0, -origin[2] / rays[..., 2], np.inf)
    segmentation = np.zeros((height, width), np.int32)
    for index, shape in enumerate(shapes, start=1):
        hit = {Ball: _hit_ball, Cuboid: _hit_box, Cylinder: _hit_cylinder}[type(shape)](origin, rays, shape)
        closer = hit < best
        best = np.where(closer, hit, best)
        segmentation[closer] = index
    rgb = np.full((height, width, 3), 150, np.uint8)
    rgb[segmentation > 0] = (200, 40, 40)
    return Scene(name=name, rgb=rgb, depth=np.where(np.isfinite(best), best, 0.0).astype(np.float32), K=K,
                 T_world_cam=T_world_cam, table_z=0.0, T_world_robot=make_transform(t=(-0.45, 0.0, 0.0)),
                 segmentation=segmentation)
