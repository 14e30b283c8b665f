"""The picking order of the objects (seed 000 §3.1): ``g = (h + 1) c e v``, highest first."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.planners.gpa.clustering import dbscan_groups
from core.planners.gpa.config import OrderConfig
from core.planners.gpa.segments import SceneSegments


@dataclass(frozen=True)
class OrderTerms:
    """The terms of eq. (1) for one object.

    Attributes:
        id: segment id.
        height: h, the mean height above the table of the lowest 90 % of the points,
            normalised by the largest over the scene (in [0, 1]).
        continuity: c, the share of the points in the largest DBSCAN cluster.
        surroundings: e, the share of the points in the object's axis-aligned box that are its own.
        volume: v, the point count normalised by the largest over the scene.
        g: (h + 1) c e v.
    """

    id: int
    height: float
    continuity: float
    surroundings: float
    volume: float
    g: float


def _continuity(labels: npt.NDArray[np.int64]) -> float:
    """Share of the points in the largest DBSCAN cluster (0 when all are noise)."""
    clustered = labels[labels >= 0]
    if clustered.size == 0:
        return 0.0
    return float(np.bincount(clustered).max() / len(labels))


def _surroundings(points: npt.NDArray[np.float64], scene_points: npt.NDArray[np.float64]) -> float:
    lo, hi = points.min(axis=0), points.max(axis=0)
    inside = np.all((scene_points >= lo) & (scene_points <= hi), axis=1)
    return float(len(points) / max(int(np.count_nonzero(inside)), len(points)))


def picking_order(segments: SceneSegments, table_z: float, config: OrderConfig | None = None) -> list[OrderTerms]:
    """Eq. (1) for every plannable segment, sorted by descending ``g`` (ties by id)."""
    config = config or OrderConfig()
    usable = [obj for obj in segments.objects if not obj.reason]
    if not usable:
        return []
    heights = []
    for obj in usable:
        z = np.sort(obj.points[:, 2] - table_z)
        heights.append(float(z[: max(1, int(np.ceil(config.height_share * len(z))))].mean()))
    max_height = max(max(heights), 1e-9)
    max_pixels = max(obj.n_pixels for obj in usable)
    labels = dbscan_groups([obj.points for obj in usable], config.continuity_eps, config.continuity_min_samples)
    terms = []
    for obj, height, object_labels in zip(usable, heights, labels, strict=True):
        h = max(height, 0.0) / max_height
        c = _continuity(object_labels)
        e = _surroundings(obj.points, segments.scene_points)
        v = obj.n_pixels / max_pixels
        terms.append(OrderTerms(obj.id, h, c, e, v, (h + 1.0) * c * e * v))
    return sorted(terms, key=lambda t: (-t.g, t.id))
