"""The suction cup planner SC (seed 000 §3.3).

Per flat face of the object (``surfaces.find_surfaces``): the RANSAC inliers are
projected onto the face plane, rasterised into a 1 mm mask and opened; the mask's
centroid and its skeleton points are the candidates. A candidate is kept when the
cup disc lies on the mask (the AND of disc and mask: no holes under the cup, not too
near an edge) and the points under the cup are flat (the irregularity filter on the
spread along the normal). The quality is the distance to the object's centroid,
d_CoG (smaller is better).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.planners.gpa.candidate import Candidate, frame_from_z, mm
from core.planners.gpa.config import SuctionConfig
from core.planners.gpa.masks import disc, disc_coverage, grid_mask, mask_centroid, skeleton_cells
from core.planners.gpa.reasons import DropLog
from core.planners.gpa.segments import ObjectSegment
from core.planners.gpa.surfaces import Surface

MIN_POINTS_UNDER_CUP = 8  # fewer points under the cup cannot tell a flat face (ours)
DOWN = np.array([0.0, 0.0, -1.0])


def plane_basis(normal: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Two (3,) unit vectors spanning the plane of ``normal`` (e1 follows world x where it can)."""
    frame = frame_from_z(normal, np.zeros(3))
    return frame[:3, 0], frame[:3, 1]


def sector_spread(offsets: npt.NDArray[np.float64], heights: npt.NDArray[np.float64], radius: float) -> float:
    """The irregularity under the cup: spread (max - min) of the mean height of 5 sectors, m.

    The sectors are the inner disc (half the radius) and four quadrants of the outer
    ring; averaging within each leaves the sensor noise out and keeps what the seed's
    z-distribution filter looks for: a tilt, a curvature, a step or an edge under the cup.
    A sector without points counts as irregular (inf).

    Args:
        offsets: (N, 2) in-plane offsets of the points from the cup centre, m.
        heights: (N,) their heights above the face plane, m.
        radius: cup radius, m.
    """
    r = np.linalg.norm(offsets, axis=1)
    quadrant = (np.floor(np.arctan2(offsets[:, 1], offsets[:, 0]) / (np.pi / 2)).astype(int) % 4) + 1
    sector = np.where(r <= radius / 2, 0, quadrant)
    means = []
    for k in range(5):
        inside = sector == k
        if not inside.any():
            return float("inf")
        means.append(float(heights[inside].mean()))
    return float(max(means) - min(means))


SEAL_RIM_SHARE = 0.95  # the simulated seal's rays run at 95 % of the cup radius (sim.execute_kinds)
SEAL_PATCH = 0.003  # m: points this close to a ray's foot average into its height (sensor noise out)


def seal_spread(offsets: npt.NDArray[np.float64], heights: npt.NDArray[np.float64], radius: float) -> float:
    """The flatness the cup's seal needs, as the simulator checks it, m: the surface's mean height
    in 9 patches (the centre and 8 on the rim, where ``sim.execute_kinds.seal_check`` casts its
    rays), and the spread (max - min) of those 9 points about their best-fit plane. A flat face
    gives 0 at any tilt; a dome, its sagitta at the rim; a sector without points, inf.

    Args:
        offsets: (N, 2) in-plane offsets from the cup centre, m (points out to radius + SEAL_PATCH).
        heights: (N,) their heights above the face plane, m.
        radius: cup radius, m.
    """
    angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
    feet = np.vstack([[0.0, 0.0], SEAL_RIM_SHARE * radius * np.column_stack([np.cos(angles), np.sin(angles)])])
    patches = []
    for foot in feet:
        near = np.linalg.norm(offsets - foot, axis=1) <= SEAL_PATCH
        if not near.any():
            return float("inf")
        patches.append([*offsets[near].mean(axis=0), float(heights[near].mean())])
    centred = np.array(patches) - np.mean(patches, axis=0)
    distance = centred @ np.linalg.svd(centred, full_matrices=False)[2][-1]
    return float(distance.max() - distance.min())


def object_radius(obj: ObjectSegment) -> float:
    """Largest distance of the object's points from its centroid, m (normalises d_CoG)."""
    return float(np.linalg.norm(obj.points - obj.centroid, axis=1).max())


def suction_candidates(
    obj: ObjectSegment, surfaces: list[Surface], config: SuctionConfig, dropped: DropLog,
    sample_spacing: float = 0.0,
) -> list[Candidate]:
    """SC candidates on the object's faces; records the dropped ones (key, reason) in ``dropped``.

    ``sample_spacing`` is the cloud's voxel size, m (closes the mask's sampling holes).
    """
    radius = max(object_radius(obj), 1e-6)
    candidates: list[Candidate] = []
    if not surfaces:
        dropped.drop("no surface", f"sc:{obj.id}")
    for k, surface in enumerate(surfaces):
        candidates += _face_candidates(obj, surface, config, radius, dropped, sample_spacing, f"sc:{obj.id}:face {k}")
    unique: dict[str, Candidate] = {}
    for c in candidates:
        unique.setdefault(c.key, c)
    return list(unique.values())


def _face_candidates(
    obj: ObjectSegment, surface: Surface, config: SuctionConfig, radius: float, dropped: DropLog,
    sample_spacing: float, face: str,
) -> list[Candidate]:
    normal = surface.normal
    tilt = float(np.degrees(np.arccos(np.clip(np.dot(-normal, DOWN), -1.0, 1.0))))
    if tilt > config.max_tilt:
        dropped.drop("face tilted away from the camera", face)
        return []
    face_points = obj.points[surface.index[surface.inliers]]
    if len(face_points) < MIN_POINTS_UNDER_CUP:
        dropped.drop("face too small for the cup", face)
        return []
    e1, e2 = plane_basis(normal)
    anchor = -surface.offset * normal  # the plane point nearest the origin
    uv = np.stack([(face_points - anchor) @ e1, (face_points - anchor) @ e2], axis=1)
    grid = grid_mask(uv, config.grid, config.opening_kernel, sample_spacing)
    centre = mask_centroid(grid.mask)
    if centre is None:
        dropped.drop("face too small for the cup", face)
        return []
    step = max(1, round(config.skeleton_step / grid.resolution))
    cells = np.vstack([np.rint(centre)[None, :].astype(np.intp), skeleton_cells(grid.mask, step)])
    coverage = disc_coverage(grid.mask, cells, disc(config.cup_radius / grid.resolution))
    on_disc = coverage >= config.cup_coverage
    cell_uv = grid.to_plane(cells)
    cell_keys = [f"sc:{obj.id}:{mm(anchor + u * e1 + v * e2)}" for u, v in cell_uv]
    if not on_disc.any():
        dropped.drop_all("face too small for the cup", cell_keys)
        return []
    dropped.drop_all("cup disc off the face", [k for k, on in zip(cell_keys, on_disc) if not on])
    all_uv = np.stack([(obj.points - anchor) @ e1, (obj.points - anchor) @ e2], axis=1)
    heights = obj.points @ normal + surface.offset
    out = []
    for point_uv, share, key in zip(cell_uv[on_disc], coverage[on_disc], np.array(cell_keys)[on_disc]):
        under = np.linalg.norm(all_uv - point_uv, axis=1) <= config.cup_radius
        under &= np.abs(heights) <= 4 * config.max_spread  # this face, not one far behind it
        if np.count_nonzero(under) < MIN_POINTS_UNDER_CUP:
            dropped.drop("too few points under the cup", str(key))
            continue
        near = np.linalg.norm(all_uv - point_uv, axis=1) <= config.cup_radius + SEAL_PATCH
        near &= np.abs(heights) <= 4 * config.max_spread
        spread = seal_spread(all_uv[near] - point_uv, heights[near], config.cup_radius)
        if spread > config.max_spread:
            dropped.drop("irregular surface under the cup", str(key))
            continue
        point = anchor + point_uv[0] * e1 + point_uv[1] * e2
        d_cog = float(np.linalg.norm(point - obj.centroid))
        out.append(
            Candidate(
                key=f"sc:{obj.id}:{mm(point)}",
                mode="suction",
                T_world_grasp=frame_from_z(-normal, point),
                width=2.0 * config.cup_radius,
                contacts=point[None, :],
                quality=float(np.clip(1.0 - d_cog / radius, 0.0, 1.0)),
                metrics={"d_cog": d_cog, "approach_tilt": tilt, "surface_spread": spread,
                         "cup_coverage": float(share)},
            )
        )
    return out
