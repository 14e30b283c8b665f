"""2D grid masks of projected points (seed 000 §3.3, §3.6): 1 mm grid, opening, skeleton."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

PAD_CELLS = 4  # empty cells around the mask, so morphology sees a border


@dataclass(frozen=True, eq=False)
class GridMask:
    """A binary mask of points projected onto a plane.

    Attributes:
        mask: (H, W) uint8, 1 where the surface is.
        origin: (2,) plane coordinates (u, v) of cell (0, 0)'s corner, m.
        resolution: cell side, m.
    """

    mask: npt.NDArray[np.uint8]
    origin: npt.NDArray[np.float64]
    resolution: float

    def to_cells(self, uv: npt.NDArray[np.float64]) -> npt.NDArray[np.intp]:
        """(N, 2) (row, col) cells of (N, 2) plane coordinates (u = col axis, v = row axis)."""
        cells = np.floor((uv - self.origin) / self.resolution).astype(np.intp)
        return cells[:, ::-1]

    def to_plane(self, cells: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
        """(N, 2) plane coordinates of (N, 2) (row, col) cell centres."""
        cells = np.asarray(cells, dtype=np.float64)
        return self.origin + (cells[:, ::-1] + 0.5) * self.resolution


def point_spacing(uv: npt.NDArray[np.float64]) -> float:
    """Median nearest-neighbour distance of (N, 2) points, m (0 for fewer than 2)."""
    from scipy.spatial import cKDTree

    if len(uv) < 2:
        return 0.0
    distances, _ = cKDTree(uv).query(uv, k=2)
    return float(np.median(distances[:, 1]))


def grid_mask(
    uv: npt.NDArray[np.float64], resolution: float, opening_kernel: int = 3, sample_spacing: float = 0.0
) -> GridMask:
    """The mask of (N, 2) plane points on a ``resolution`` grid, after a morphological opening.

    Each point sets its cell (§3.3). A thinned cloud is sparser than 1 mm, which would
    leave sampling holes that the opening keeps, so the cells are first closed with a
    disc 1.5 times ``sample_spacing`` (the cloud's voxel, m) wide (ours); then the
    seed's opening with an ``opening_kernel`` square removes thin spurs.
    """
    import cv2

    lo = uv.min(axis=0) - PAD_CELLS * resolution
    hi = uv.max(axis=0) + PAD_CELLS * resolution
    shape = (int(np.ceil((hi[1] - lo[1]) / resolution)) + 1, int(np.ceil((hi[0] - lo[0]) / resolution)) + 1)
    grid = GridMask(np.zeros(shape, dtype=np.uint8), lo, resolution)
    cells = grid.to_cells(uv)
    grid.mask[cells[:, 0], cells[:, 1]] = 1
    gap = int(np.ceil(1.5 * sample_spacing / resolution))
    if gap > 1:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * gap + 1, 2 * gap + 1))
        closed = cv2.morphologyEx(grid.mask, cv2.MORPH_CLOSE, kernel)
        grid.mask[:] = closed
    opened = cv2.morphologyEx(grid.mask, cv2.MORPH_OPEN, np.ones((opening_kernel, opening_kernel), np.uint8))
    grid.mask[:] = opened
    return grid


def disc(radius_cells: float) -> npt.NDArray[np.intp]:
    """(D, 2) (row, col) offsets of the cells of a binary disc of the given radius."""
    r = int(np.ceil(radius_cells))
    rows, cols = np.mgrid[-r : r + 1, -r : r + 1]
    inside = rows**2 + cols**2 <= radius_cells**2
    return np.stack([rows[inside], cols[inside]], axis=1)


def disc_coverage(mask: npt.NDArray[np.uint8], centres: npt.NDArray[np.intp], offsets: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
    """(N,) share of each disc (cells ``centre + offsets``) that lies on the mask: the AND of §3.3."""
    cells = centres[:, None, :] + offsets[None, :, :]
    inside = (cells[..., 0] >= 0) & (cells[..., 0] < mask.shape[0]) & (cells[..., 1] >= 0) & (cells[..., 1] < mask.shape[1])
    rows = np.clip(cells[..., 0], 0, mask.shape[0] - 1)
    cols = np.clip(cells[..., 1], 0, mask.shape[1] - 1)
    return (mask[rows, cols].astype(bool) & inside).mean(axis=1)


def skeleton_cells(mask: npt.NDArray[np.uint8], step_cells: int) -> npt.NDArray[np.intp]:
    """(S, 2) (row, col) skeleton cells of the mask (scikit-image's skeletonize), thinned to ``step_cells``."""
    from skimage.morphology import skeletonize

    cells = np.argwhere(skeletonize(mask.astype(bool)))
    if len(cells) == 0:
        return cells.astype(np.intp)
    keep = np.unique(cells // max(step_cells, 1), axis=0, return_index=True)[1]
    return cells[np.sort(keep)].astype(np.intp)


def mask_centroid(mask: npt.NDArray[np.uint8]) -> npt.NDArray[np.float64] | None:
    """(2,) (row, col) centroid of the mask's cells (image moments), or None when empty."""
    cells = np.argwhere(mask > 0)
    if len(cells) == 0:
        return None
    return cells.mean(axis=0)
