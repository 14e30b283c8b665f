"""The two-finger planners Cluster (seed 000 §3.5) and BBox (§3.6), on vertical walls.

Both build abstract vertical walls around the object, pair quasi-parallel walls that
face each other, and grip between them; they differ in where the walls come from:

- Cluster: the alpha-shape contours (shapely's ``concave_hull``) of the object's
  DBSCAN surfaces projected onto the table, close contours joined; each contour
  edge is a wall of a set height below its top, and walls longer than the mean are
  split to the mean width. The grip point is the centroid projected onto both walls,
  or, when a projection misses a wall, the middle (median) of the walls' overlap.
  Grip height: one wall height below the lower wall top.
- BBox: the minimum-area rectangle (OpenCV) of the object's projected 1 mm mask;
  upper corners at the height of the nearest points, lower corners by eq. (4),
  ``lower_z = upper_z - 1.8 (max upper_z - CoG_z)``; each side is split into
  finger-width walls; the grip height is CoG_z.

Quality (both): the mean of ``1 - d_CoG / r`` (r: the object's radius) and
``depth / finger_depth`` (capped at 1), our normalisation of the seed's "average of
the distance from the centroid and the grasp depth".
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.grasps import GripperSpec
from core.planners.gpa.candidate import Candidate, mm
from core.planners.gpa.config import TwoFingerConfig
from core.planners.gpa.masks import grid_mask
from core.planners.gpa.reasons import DropLog
from core.planners.gpa.segments import ObjectSegment
from core.planners.gpa.suction import object_radius
from core.planners.gpa.surfaces import Surface

DOWN = np.array([0.0, 0.0, -1.0])
PALM_MARGIN = 0.005  # m: the palm stays this far above the object's top (ours)
MASK_GRID = 0.001  # m, the BBox mask grid (§3.6 reuses §3.3's 1 mm)
TOP_RADIUS = 0.005  # m: points this near a wall edge give its top height (ours)


@dataclass(frozen=True)
class Wall:
    """A vertical wall: a horizontal top edge from ``a`` to ``b`` (xy, m), its outward normal and height."""

    a: npt.NDArray[np.float64]
    b: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    top_z: float
    bottom_z: float

    @property
    def direction(self) -> npt.NDArray[np.float64]:
        d = self.b - self.a
        return d / np.linalg.norm(d)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @property
    def centre(self) -> npt.NDArray[np.float64]:
        return 0.5 * (self.a + self.b)


def split_wall(wall: Wall, width: float) -> list[Wall]:
    """The wall cut into ``ceil(length / width)`` equal pieces."""
    n = max(1, int(np.ceil(wall.length / width - 1e-9)))
    ts = np.linspace(0.0, 1.0, n + 1)
    return [Wall(wall.a + t0 * (wall.b - wall.a), wall.a + t1 * (wall.b - wall.a), wall.normal,
                 wall.top_z, wall.bottom_z) for t0, t1 in itertools.pairwise(ts)]


def _edge_walls(ring: npt.NDArray[np.float64], points: npt.NDArray[np.float64], height: float) -> list[Wall]:
    """Walls of a counter-clockwise closed (V, 2) ring; tops from the points near each edge."""
    walls = []
    for a, b in itertools.pairwise(ring):
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-4:
            continue
        normal = np.array([d[1], -d[0]]) / length  # outward for a counter-clockwise ring
        t = np.clip((points[:, :2] - a) @ d / length**2, 0.0, 1.0)
        near = np.linalg.norm(points[:, :2] - (a + t[:, None] * d), axis=1) <= TOP_RADIUS
        if not near.any():
            continue
        top = float(np.percentile(points[near, 2], 95))
        walls.append(Wall(a, b, normal, top, top - height))
    return walls


def cluster_walls(
    obj: ObjectSegment, surfaces: list[Surface], config: TwoFingerConfig
) -> list[Wall]:
    """Cluster's walls: alpha-shape contours of the surfaces, joined, split to the mean width."""
    import shapely
    from shapely.geometry import MultiPoint, Polygon
    from shapely.geometry.polygon import orient

    shapes = []
    for surface in surfaces:
        xy = obj.points[surface.index, :2]
        hull = shapely.concave_hull(MultiPoint(xy), ratio=config.alpha_ratio)
        if hull.geom_type == "Polygon" and hull.area > 0:
            shapes.append(hull.buffer(config.join_distance / 2.0))
    if not shapes:
        return []
    merged = shapely.unary_union(shapes).buffer(-config.join_distance / 2.0)
    polygons = [merged] if merged.geom_type == "Polygon" else list(getattr(merged, "geoms", []))
    walls: list[Wall] = []
    for polygon in polygons:
        if not isinstance(polygon, Polygon) or polygon.is_empty:
            continue
        ring = np.asarray(orient(polygon.simplify(config.simplify), 1.0).exterior.coords)
        walls += _edge_walls(ring, obj.points, config.wall_height)
    if not walls:
        return []
    mean_width = float(np.mean([w.length for w in walls]))
    return [piece for wall in walls for piece in split_wall(wall, mean_width)]


def bbox_corners(obj: ObjectSegment, config: TwoFingerConfig, sample_spacing: float = 0.0) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """BBox's box: (4, 2) counter-clockwise xy corners, (4,) upper z and (4,) lower z (eq. 4)."""
    import cv2

    xy = obj.points[:, :2]
    grid = grid_mask(xy, MASK_GRID, sample_spacing=sample_spacing)
    cells = np.argwhere(grid.mask > 0)
    if len(cells) < 3:
        cells = grid.to_cells(xy)
    rect = cv2.minAreaRect(cells[:, ::-1].astype(np.float32))  # (x = col, y = row)
    box_cells = cv2.boxPoints(rect)[:, ::-1]  # back to (row, col)
    corners = grid.origin + (box_cells[:, ::-1] + 0.5) * grid.resolution
    centre = corners.mean(axis=0)
    order = np.argsort(np.arctan2(corners[:, 1] - centre[1], corners[:, 0] - centre[0]))
    corners = corners[order]
    nearest = np.argmin(np.linalg.norm(xy[None, :, :] - corners[:, None, :], axis=2), axis=1)
    upper = obj.points[nearest, 2]
    cog_z = float(obj.centroid[2])
    lower = upper - config.bbox_depth_factor * (upper.max() - cog_z)
    return corners, upper, lower


def bbox_walls(
    obj: ObjectSegment, config: TwoFingerConfig, finger_width: float, sample_spacing: float = 0.0
) -> list[list[Wall]]:
    """BBox's walls: the 4 sides of the box (counter-clockwise), each split into finger-width walls."""
    corners, upper, lower = bbox_corners(obj, config, sample_spacing)
    sides = []
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        d = b - a
        length = float(np.linalg.norm(d))
        normal = np.array([d[1], -d[0]]) / max(length, 1e-9)
        top = float(upper.max())  # the box's top: eq. (4) measures every corner from it
        bottom = float(max(lower[k], lower[(k + 1) % 4]))
        side = Wall(a, b, normal, top, bottom)
        sides.append(split_wall(side, finger_width) if length > 1e-4 else [])
    return sides


def finger_opening(
    points: npt.NDArray[np.float64], centre: npt.NDArray[np.float64], closing: npt.NDArray[np.float64],
    width: float, gripper: GripperSpec, config: TwoFingerConfig,
) -> float | None:
    """The finger opening, m, of a top-down grip at ``centre`` closing along ``closing`` (3,), or None.

    The fingers must come down outside every point of the object in their strip (the
    finger width either side of the closing line) from the grip height up: the walls'
    distance ``width`` or that extent, whichever is wider, plus ``opening_margin`` a side.
    A wall pair from the top face's contour would otherwise drop the fingers onto a
    side that slopes outwards below it. None when that is wider than the hand opens.
    """
    along = np.cross(DOWN, closing)
    offset = points - centre
    in_strip = (np.abs(offset @ along) <= gripper.finger_width / 2 + config.opening_margin) & (offset[:, 2] >= 0.0)
    half = max(width / 2.0, float(np.abs(offset[in_strip] @ closing).max()) if in_strip.any() else 0.0)
    opening = 2.0 * (half + config.opening_margin)
    return opening if opening <= gripper.max_width else None


def _grip(
    wall_i: Wall,
    wall_j: Wall,
    obj: ObjectSegment,
    centroid_projection: bool,
    grip_z: float,
    gripper: GripperSpec,
    config: TwoFingerConfig,
    table_z: float,
    mode: str,
    dropped: DropLog,
    subject: str,
) -> Candidate | None:
    """The grasp between two walls, or None (the reason recorded in ``dropped`` for ``subject``)."""
    cos = float(np.dot(wall_i.normal, -wall_j.normal))
    angle = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    if angle > config.max_parallel_angle:
        dropped.drop("walls not quasi-parallel", subject)
        return None
    closing = wall_i.normal - wall_j.normal
    closing /= np.linalg.norm(closing)
    if np.dot(wall_j.centre - wall_i.centre, closing) >= 0:  # j must lie behind i's outward side
        dropped.drop("walls not facing each other", subject)
        return None
    along = np.array([-closing[1], closing[0]])
    t_i = sorted([float(wall_i.a @ along), float(wall_i.b @ along)])
    t_j = sorted([float(wall_j.a @ along), float(wall_j.b @ along)])
    low, high = max(t_i[0], t_j[0]), min(t_i[1], t_j[1])
    if high <= low:
        dropped.drop("walls not opposite each other", subject)
        return None
    t_cog = float(obj.centroid[:2] @ along)
    if centroid_projection and low <= t_cog <= high:
        t = t_cog
    else:
        t = float(np.median([t_i[0], t_i[1], t_j[0], t_j[1]]))  # the middle of the overlap
    s_i, s_j = float(wall_i.a @ closing), float(wall_j.a @ closing)
    width = abs(s_i - s_j)
    if not gripper.min_width <= width <= gripper.max_width - PALM_MARGIN:
        dropped.drop("walls too far apart" if width > gripper.min_width else "walls too close", subject)
        return None
    vertex_z = float(obj.points[:, 2].max())
    # the origin is the TCP, tip_offset above the fingertips; the palm's underside is finger_depth
    # above the tips and stays PALM_MARGIN above the object's top
    z = max(grip_z, vertex_z + PALM_MARGIN - gripper.finger_depth + gripper.tip_offset,
            table_z + config.min_grip_height)
    if z > min(wall_i.top_z, wall_j.top_z):
        dropped.drop("no wall to grip above the table", subject)
        return None
    middle_xy = t * along + 0.5 * (s_i + s_j) * closing
    centre = np.array([middle_xy[0], middle_xy[1], z])
    y = np.array([closing[0], closing[1], 0.0])
    opening = finger_opening(obj.points, centre, y, width, gripper, config)
    if opening is None:
        dropped.drop("object wider than the hand between the fingers", subject)
        return None
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = np.cross(y, DOWN), y, DOWN, centre
    contacts = np.stack([centre - 0.5 * width * y, centre + 0.5 * width * y])
    d_cog = float(np.linalg.norm(centre - obj.centroid))
    depth = vertex_z - z
    quality = 0.5 * (np.clip(1.0 - d_cog / max(object_radius(obj), 1e-6), 0.0, 1.0)
                     + min(depth / gripper.finger_depth, 1.0))
    prefix = "cluster" if mode == "cluster" else "bbox"
    return Candidate(
        key=f"{prefix}:{obj.id}:{mm(centre)}:{round(float(np.degrees(np.arctan2(y[1], y[0]))) % 180)}",
        mode=mode,
        T_world_grasp=T,
        width=opening,
        contacts=contacts,
        quality=float(quality),
        metrics={"d_cog": d_cog, "grip_depth": depth, "wall_angle": angle, "approach_tilt": 0.0},
    )


def _unique(found: list[tuple[str, Candidate]], dropped: DropLog) -> list[Candidate]:
    """The candidates of (wall-pair subject, candidate) pairs, one per key (a repeat is recorded as dropped)."""
    seen: dict[str, Candidate] = {}
    for subject, c in found:
        if c.key in seen:
            dropped.drop(f"the same grasp as {c.key}", subject)
        else:
            seen[c.key] = c
    return list(seen.values())


def cluster_candidates(
    obj: ObjectSegment, surfaces: list[Surface], table_z: float, gripper: GripperSpec,
    config: TwoFingerConfig, dropped: DropLog,
) -> list[Candidate]:
    """Cluster's two-finger candidates of one object (a wall pair's subject: ``cluster:<id>:walls i-j``)."""
    walls = cluster_walls(obj, surfaces, config)
    if len(walls) < 2:
        dropped.drop("fewer than two walls", f"cluster:{obj.id}")
        return []
    out = []
    for i in range(len(walls)):
        for j in range(i + 1, len(walls)):
            wall_i, wall_j = walls[i], walls[j]
            grip_z = min(wall_i.top_z, wall_j.top_z) - config.wall_height
            subject = f"cluster:{obj.id}:walls {i}-{j}"
            c = _grip(wall_i, wall_j, obj, True, grip_z, gripper, config, table_z, "cluster", dropped, subject)
            if c is not None:
                out.append((subject, c))
    return _unique(out, dropped)


def bbox_candidates(
    obj: ObjectSegment, table_z: float, gripper: GripperSpec, config: TwoFingerConfig, dropped: DropLog,
    sample_spacing: float = 0.0,
) -> list[Candidate]:
    """BBox's two-finger candidates of one object (grip height CoG_z; spacing: the cloud's voxel, m;
    a wall pair's subject: ``bbox:<id>:sides <k>.<a>-<k+2>.<b>``)."""
    sides = bbox_walls(obj, config, gripper.finger_width, sample_spacing)
    cog_z = float(obj.centroid[2])
    out = []
    for k in (0, 1):
        for a, wall_i in enumerate(sides[k]):
            for b, wall_j in enumerate(sides[k + 2]):
                subject = f"bbox:{obj.id}:sides {k}.{a}-{k + 2}.{b}"
                c = _grip(wall_i, wall_j, obj, False, cog_z, gripper, config, table_z, "bbox", dropped, subject)
                if c is not None:
                    out.append((subject, c))
    return _unique(out, dropped)
