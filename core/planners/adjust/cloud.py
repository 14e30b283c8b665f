"""The cloud an adjustment runs on: table dropped, thinned to one point a voxel, normals, a KD-tree."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from core.planners.adjust.config import AdjustConfig

MIN_NORMAL_POINTS = 3  # a PCA normal needs three points


class EmptyCloudError(ValueError):
    """The adjustment's view holds no usable point (one line naming the view)."""


@dataclass(frozen=True, eq=False)
class PreparedCloud:
    """Object points of one view, ready for the cost.

    Attributes:
        points: (N, 3) float64 world points above the table, m (one per voxel).
        normals: (N, 3) float64 unit normals (sign arbitrary: the cost uses cos²).
        tree: a ``scipy.spatial.cKDTree`` over ``points``.
        table_z: the table height the cloud was cut at, m.
    """

    points: npt.NDArray[np.float64]
    normals: npt.NDArray[np.float64]
    tree: cKDTree
    table_z: float

    def __len__(self) -> int:
        return int(self.points.shape[0])


def voxel_downsample(points: npt.NDArray[np.float64], voxel: float) -> npt.NDArray[np.float64]:
    """(M, 3) the mean point of each occupied voxel of side ``voxel`` m, in voxel order."""
    if points.shape[0] == 0:
        return points.reshape(0, 3)
    cells = np.floor(points / voxel).astype(np.int64)
    cells -= cells.min(axis=0)
    extent = cells.max(axis=0) + 1
    keys = (cells[:, 0] * extent[1] + cells[:, 1]) * extent[2] + cells[:, 2]  # one int per voxel
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((counts.shape[0], 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]


def estimate_normals(points: npt.NDArray[np.float64], tree: cKDTree, neighbours: int) -> npt.NDArray[np.float64]:
    """(N, 3) unit normals: the least-variance axis of each point's ``neighbours`` nearest points."""
    n = points.shape[0]
    if n < MIN_NORMAL_POINTS:
        return np.tile([0.0, 0.0, 1.0], (n, 1))
    k = min(neighbours, n)
    _, index = tree.query(points, k=k)
    patches = points[index]  # (N, k, 3)
    centred = patches - patches.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", centred, centred) / k
    _, vectors = np.linalg.eigh(covariance)  # ascending eigenvalues
    return vectors[:, :, 0]


def prepare_cloud(
    points_world: npt.ArrayLike, table_z: float, config: AdjustConfig, source: str = "view"
) -> PreparedCloud:
    """Drop invalid and table points, thin to ``config.voxel``, estimate normals, build the tree.

    Args:
        points_world: (N, 3) world points, m (NaN rows are dropped).
        table_z: table height, m; points below ``table_z + config.table_margin`` are dropped.
        config: the adjustment settings.
        source: what the points are, for the error message (e.g. ``near-field view``).

    Raises:
        EmptyCloudError: no point is left above the table.
    """
    points = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    points = points[np.all(np.isfinite(points), axis=1)]
    points = points[points[:, 2] >= table_z + config.table_margin]
    points = voxel_downsample(points, config.voxel)
    if points.shape[0] == 0:
        raise EmptyCloudError(f"{source}: points: no point above the table (table_z = {table_z:.3f} m)")
    tree = cKDTree(points)
    normals = estimate_normals(points, tree, config.normal_neighbours)
    return PreparedCloud(points, normals, tree, float(table_z))
