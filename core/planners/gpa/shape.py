"""Sphericity rho and roundness phi of an object (seed 000 §3.2).

rho: the seed integrates the three normalised 200-bin histograms of the normal
components, ``rho = (integral of Hx + Hy + Hz) / 3``. Taken literally every
normalised histogram integrates to 1; we read it as the spread of the normals and
integrate the indicator of an occupied interval instead: rho is the mean over the
three axes of the share of the 200 intervals holding at least half of a uniform
share (``0.5 / bins``) of the normals. A flat face fills a few intervals around its
normal (rho near 0.1 with sensor noise, about 0.3 for a box's three visible faces);
a ball's normals cover most of them (rho 0.6 and above). This is our choice.

phi: ``4 pi A / P^2`` of the convex hull of the points projected onto the table
(scipy's Qhull instead of the seed's Jarvis march; the hull is the same).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

OCCUPIED_SHARE = 0.5  # an interval is occupied with half a uniform share of the normals (ours)


def sphericity(normals: npt.NDArray[np.float64], bins: int = 200) -> float:
    """rho in [0, 1] of (N, 3) unit normals: mean share of occupied histogram intervals over the 3 axes."""
    if len(normals) == 0:
        return 0.0
    total = 0.0
    for axis in range(3):
        counts, _ = np.histogram(np.clip(normals[:, axis], -1.0, 1.0), bins=bins, range=(-1.0, 1.0))
        total += float(np.mean(counts / len(normals) >= OCCUPIED_SHARE / bins))
    return total / 3.0


def hull_area_perimeter(xy: npt.NDArray[np.float64]) -> tuple[float, float]:
    """Area (m²) and perimeter (m) of the convex hull of (N, 2) points (0, 0 when degenerate)."""
    from scipy.spatial import ConvexHull, QhullError

    if len(xy) < 3:
        return 0.0, 0.0
    try:
        hull = ConvexHull(xy)
    except QhullError:
        return 0.0, 0.0
    corners = xy[hull.vertices]  # counter-clockwise
    x, y = corners[:, 0], corners[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))  # shoelace
    perimeter = float(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1).sum())
    return area, perimeter


def hull_centroid(xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64] | None:
    """(2,) area centroid of the convex hull of (N, 2) points, or None when the hull is degenerate."""
    from scipy.spatial import ConvexHull, QhullError

    if len(xy) < 3:
        return None
    try:
        corners = xy[ConvexHull(xy).vertices]
    except QhullError:
        return None
    x, y = corners[:, 0], corners[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y  # shoelace terms
    area = 0.5 * cross.sum()
    if abs(area) < 1e-12:
        return None
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6.0 * area)
    cy = ((y + np.roll(y, -1)) * cross).sum() / (6.0 * area)
    return np.array([cx, cy])


def roundness(points: npt.NDArray[np.float64]) -> float:
    """phi = 4 pi A / P² of the convex hull of (N, 3) points projected onto the xy plane (1 = circle)."""
    area, perimeter = hull_area_perimeter(points[:, :2])
    if perimeter <= 0:
        return 0.0
    return float(4.0 * np.pi * area / perimeter**2)
