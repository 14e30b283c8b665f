"""Surfaces of an object (seed 000 §3.3, §3.5): two DBSCAN passes and a RANSAC plane each.

First DBSCAN runs on the points with their normals, multiplied by a large scalar, as
three extra coordinates, so points of one orientation cluster together; a second
DBSCAN on the plain coordinates of each cluster splits similar faces that a gap
separates. open3d's RANSAC then fits each surface's plane.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.planners.gpa.clustering import dbscan_groups
from core.planners.gpa.config import SurfaceConfig


@dataclass(frozen=True, eq=False)
class Surface:
    """One surface of an object.

    Attributes:
        index: (M,) int indices into the object's points.
        normal: (3,) unit plane normal, towards the camera side of the points.
        offset: plane offset d of ``normal . x + d = 0``, m.
        inliers: (M,) bool, the RANSAC inliers among ``index``.
    """

    index: npt.NDArray[np.intp]
    normal: npt.NDArray[np.float64]
    offset: float
    inliers: npt.NDArray[np.bool_]

    @property
    def inlier_share(self) -> float:
        """Share of the surface's points within the RANSAC distance of its plane."""
        return float(self.inliers.mean()) if self.inliers.size else 0.0


def _fit_plane(
    points: npt.NDArray[np.float64], normals: npt.NDArray[np.float64], config: SurfaceConfig, seed: int
) -> tuple[npt.NDArray[np.float64], float, npt.NDArray[np.bool_]]:
    import open3d as o3d

    o3d.utility.random.seed(seed)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    # probability 1 runs every iteration: open3d's early stop depends on its threads' timing, so
    # with the default the same seed gave different planes from run to run (open3d 0.20).
    model, inliers = cloud.segment_plane(
        distance_threshold=config.ransac_distance, ransac_n=3, num_iterations=config.ransac_iterations,
        probability=1.0,
    )
    normal = np.asarray(model[:3], dtype=np.float64)
    length = float(np.linalg.norm(normal))
    normal, offset = normal / length, float(model[3]) / length
    if np.dot(normal, normals.mean(axis=0)) < 0:
        normal, offset = -normal, -offset
    mask = np.zeros(len(points), dtype=bool)
    mask[np.asarray(inliers, dtype=np.intp)] = True
    return normal, offset, mask


def find_surfaces(
    points: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    config: SurfaceConfig | None = None,
    seed: int = 0,
) -> list[Surface]:
    """The surfaces of one object's (N, 3) points with (N, 3) normals, largest first."""
    return find_surfaces_many([(points, normals)], config, seed)[0]


def find_surfaces_many(
    objects: Sequence[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]],
    config: SurfaceConfig | None = None,
    seed: int = 0,
) -> list[list[Surface]]:
    """``find_surfaces`` of several objects' (points, normals), with one DBSCAN call per pass."""
    config = config or SurfaceConfig()
    first = dbscan_groups([np.hstack([p, config.normal_scale * n]) for p, n in objects], config.eps,
                          config.min_samples)
    groups: list[tuple[int, npt.NDArray[np.intp]]] = []  # (object, point indices) of each orientation cluster
    for k, labels in enumerate(first):
        for label in np.unique(labels[labels >= 0]):
            group = np.flatnonzero(labels == label)
            if len(group) >= config.min_points:
                groups.append((k, group))
    second = dbscan_groups([objects[k][0][group] for k, group in groups], config.eps, config.min_samples)
    surfaces: list[list[Surface]] = [[] for _ in objects]
    for (k, group), sub in zip(groups, second, strict=True):
        points, normals = objects[k]
        for part in np.unique(sub[sub >= 0]):
            index = group[sub == part]
            if len(index) < config.min_points:
                continue
            normal, offset, inliers = _fit_plane(points[index], normals[index], config, seed)
            surfaces[k].append(Surface(index.astype(np.intp), normal, offset, inliers))
    return [sorted(s, key=lambda f: (-len(f.index), int(f.index[0]))) for s in surfaces]


def irregularity(surfaces: list[Surface], n_points: int, large_share: float, min_inliers: float = 0.8) -> float:
    """1 - the share of the object's points on large flat faces (§3: Cluster when low, BBox when high).

    A face is large when it holds ``large_share`` of the points and flat when at least
    ``min_inliers`` of them are RANSAC inliers.
    """
    if n_points == 0:
        return 1.0
    flat = sum(
        len(s.index) for s in surfaces if len(s.index) >= large_share * n_points and s.inlier_share >= min_inliers
    )
    return float(1.0 - flat / n_points)
