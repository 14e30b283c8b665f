"""Oriented grasp rectangles on the image (seed 002's five-parameter form) and the Cornell metric.

A grasp rectangle is ``(x, y, θ, h, w)`` in image pixels (seed 002 §3.3, after Jiang
et al. and Lenz et al.):

- ``centre (x, y)``: (u = column, v = row), the grasp centre on the image;
- ``angle θ``: direction of the gripper's *closing* axis, radians from the image +u
  axis towards +v (clockwise on screen), defined modulo π and stored in [-π/2, π/2);
- ``width w``: the rectangle's extent along the closing axis, px: the gripper opening;
- ``height h``: its extent across it, px: the finger (jaw) size.

Corner order (as in the Cornell files, GG-CNN's reading of them): p0 → p1 runs along
the closing axis (length w), p1 → p2 across it (length h), p2 → p3 back along it.

**Rectangle metric** (Cornell; seed 002 §3.1, Jiang et al. 2011): a predicted
rectangle is correct when, for some ground-truth positive rectangle, the Jaccard
index (area of intersection / area of union) is above 25 % *and* the angle
difference (modulo π) is below 30°.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

# Cornell rectangle metric (Jiang et al. 2011; seed 002 §3.1).
JACCARD_THRESHOLD = 0.25  # IoU must be above this
ANGLE_THRESHOLD_DEG = 30.0  # angle difference must be below this, degrees


def wrap_angle(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Angles (any shape, rad) wrapped into [-π/2, π/2): a rectangle's axis is defined modulo π."""
    angle = np.asarray(angle, dtype=np.float64)
    return (angle + np.pi / 2) % np.pi - np.pi / 2


def angle_difference(a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """|a − b| modulo π, in [0, π/2] rad (broadcasting)."""
    d = np.abs(wrap_angle(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)))
    return np.minimum(d, np.pi - d)


@dataclass(frozen=True, eq=False)
class Rectangles:
    """N grasp rectangles as a struct of arrays (image pixels).

    Attributes:
        centre: (N, 2) float64 (u, v) px.
        angle: (N,) float64 closing-axis direction, rad, wrapped to [-π/2, π/2).
        width: (N,) float64 extent along the closing axis (gripper opening), px.
        height: (N,) float64 extent across it (finger size), px.
    """

    centre: npt.NDArray[np.float64]
    angle: npt.NDArray[np.float64]
    width: npt.NDArray[np.float64]
    height: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        centre = np.asarray(self.centre, dtype=np.float64).reshape(-1, 2)
        n = centre.shape[0]
        object.__setattr__(self, "centre", centre)
        for name in ("angle", "width", "height"):
            value = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if value.shape != (n,):
                raise ValueError(f"Rectangles.{name}: expected shape ({n},), got {value.shape}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "angle", wrap_angle(self.angle))
        if not (np.all(np.isfinite(centre)) and np.all(np.isfinite(self.width)) and np.all(np.isfinite(self.height))):
            raise ValueError("Rectangles: expected finite centres and sizes")
        if np.any(self.width < 0) or np.any(self.height < 0):
            raise ValueError("Rectangles.width/height: expected sizes >= 0 px")

    def __len__(self) -> int:
        return int(self.centre.shape[0])

    @classmethod
    def empty(cls) -> Rectangles:
        """No rectangles."""
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0))

    @classmethod
    def from_params(cls, params: npt.ArrayLike) -> Rectangles:
        """From an (N, 5) array of (x, y, θ rad, h, w) rows, the seed's order."""
        p = np.asarray(params, dtype=np.float64).reshape(-1, 5)
        return cls(p[:, :2], p[:, 2], width=p[:, 4], height=p[:, 3])

    def params(self) -> npt.NDArray[np.float64]:
        """(N, 5) (x, y, θ rad, h, w) rows."""
        return np.column_stack([self.centre, self.angle, self.height, self.width])

    def subset(self, selector: npt.ArrayLike) -> Rectangles:
        """The rectangles picked by a (N,) bool mask or an index array."""
        s = np.asarray(selector)
        if s.dtype != bool:
            s = s.astype(np.intp).reshape(-1)
        return Rectangles(self.centre[s], self.angle[s], self.width[s], self.height[s])

    @classmethod
    def concat(cls, parts: list[Rectangles]) -> Rectangles:
        """All rectangles of ``parts``, in order."""
        if not parts:
            return cls.empty()
        return cls(
            np.concatenate([p.centre for p in parts]),
            np.concatenate([p.angle for p in parts]),
            np.concatenate([p.width for p in parts]),
            np.concatenate([p.height for p in parts]),
        )

    def corners(self) -> npt.NDArray[np.float64]:
        """(N, 4, 2) corners (u, v) px in Cornell order (p0 → p1 along the closing axis)."""
        along = np.stack([np.cos(self.angle), np.sin(self.angle)], axis=1)  # (N, 2)
        across = np.stack([-np.sin(self.angle), np.cos(self.angle)], axis=1)
        a = along * (self.width[:, None] / 2)
        b = across * (self.height[:, None] / 2)
        c = self.centre
        return np.stack([c - a - b, c + a - b, c + a + b, c - a + b], axis=1)

    @classmethod
    def from_corners(cls, corners: npt.ArrayLike) -> Rectangles:
        """From (N, 4, 2) corners in Cornell order; a non-rectangular quad gets its best-fit box.

        Centre = the corners' mean, angle = direction of p0 → p1, width = mean length
        of the two closing-axis edges, height = mean length of the other two.
        """
        q = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
        centre = q.mean(axis=1)
        e01, e12, e32, e03 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 1], q[:, 2] - q[:, 3], q[:, 3] - q[:, 0]
        along = e01 + e32
        angle = np.arctan2(along[:, 1], along[:, 0])
        width = 0.5 * (np.linalg.norm(e01, axis=1) + np.linalg.norm(e32, axis=1))
        height = 0.5 * (np.linalg.norm(e12, axis=1) + np.linalg.norm(e03, axis=1))
        return cls(centre, angle, width, height)

    def area(self) -> npt.NDArray[np.float64]:
        """(N,) areas, px²."""
        return self.width * self.height


def _intersection_area(quad_a: npt.NDArray[np.float64], quad_b: npt.NDArray[np.float64]) -> float:
    area, _ = cv2.intersectConvexConvex(quad_a.astype(np.float32), quad_b.astype(np.float32))
    return max(float(area), 0.0)


def jaccard(a: Rectangles, b: Rectangles) -> npt.NDArray[np.float64]:
    """(len(a), len(b)) Jaccard index (IoU) of every pair of rectangles, in [0, 1]."""
    out = np.zeros((len(a), len(b)))
    if not len(a) or not len(b):
        return out
    corners_a, corners_b = a.corners(), b.corners()
    area_a, area_b = a.area(), b.area()
    # Only pairs whose bounding circles overlap can intersect.
    radius_a = 0.5 * np.hypot(a.width, a.height)
    radius_b = 0.5 * np.hypot(b.width, b.height)
    gap = np.linalg.norm(a.centre[:, None, :] - b.centre[None, :, :], axis=2)
    for i, j in zip(*np.nonzero(gap < radius_a[:, None] + radius_b[None, :])):
        inter = _intersection_area(corners_a[i], corners_b[j])
        union = area_a[i] + area_b[j] - inter
        out[i, j] = inter / union if union > 0 else 0.0
    return out


def rectangle_matches(
    predicted: Rectangles,
    truth: Rectangles,
    jaccard_threshold: float = JACCARD_THRESHOLD,
    angle_threshold_deg: float = ANGLE_THRESHOLD_DEG,
) -> npt.NDArray[np.bool_]:
    """(len(predicted),) True where a prediction is correct by the Cornell rectangle metric.

    Correct = for some ground-truth positive rectangle, IoU > ``jaccard_threshold``
    and angle difference < ``angle_threshold_deg``.
    """
    if not len(predicted) or not len(truth):
        return np.zeros(len(predicted), dtype=bool)
    iou = jaccard(predicted, truth)
    close = np.rad2deg(angle_difference(predicted.angle[:, None], truth.angle[None, :])) < angle_threshold_deg
    return np.any((iou > jaccard_threshold) & close, axis=1)

