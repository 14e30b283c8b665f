"""Candidate rectangles on a scene's object masks: what the simulator labels, and a baseline.

For training data (issue 16 §1) each object gets rectangles through its mask
pixels at a uniform angle. Most (*guided*) are moved onto the midpoint of the mask's
chord through the drawn pixel along the closing axis and take the chord's length
plus a margin as their width (so the fingers open around the object, centred); the
others keep the drawn pixel as centre and a uniform random width (so the set also
holds off-centre, too narrow and too wide ones). The height (finger
size) is drawn from a narrow range around the Panda pad's size on the image.

The same sampler with ``guided_fraction = 0`` is the *random rectangle on the
object's mask* baseline of the rectangle metric.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.cnn.rectangles import Rectangles


@dataclass(frozen=True)
class SamplingConfig:
    """How rectangles are drawn (pixel figures for the generator's 640×480 camera at ~0.7 m).

    Attributes:
        per_object: rectangles per object.
        guided_fraction: share whose width follows the object's extent along the axis.
        margin_px: (low, high) uniform margin added to the extent, px (both sides together).
        random_width_px: (low, high) uniform width of the unguided ones, px.
        height_px: (low, high) uniform height (finger size), px. The Panda's 18 mm pad
            is about 19 px at 0.72 m with f = 761 px.
        min_mask_pixels: objects with fewer visible pixels get no rectangles.
    """

    per_object: int = 24
    guided_fraction: float = 0.8
    margin_px: tuple[float, float] = (10.0, 50.0)
    random_width_px: tuple[float, float] = (10.0, 120.0)
    height_px: tuple[float, float] = (14.0, 26.0)
    min_mask_pixels: int = 60

    def __post_init__(self) -> None:
        if self.per_object < 1:
            raise ValueError(f"SamplingConfig.per_object: expected >= 1, got {self.per_object}")
        if not 0.0 <= self.guided_fraction <= 1.0:
            raise ValueError(f"SamplingConfig.guided_fraction: expected [0, 1], got {self.guided_fraction}")
        for name in ("margin_px", "random_width_px", "height_px"):
            low, high = getattr(self, name)
            if not 0 <= low <= high:
                raise ValueError(f"SamplingConfig.{name}: expected 0 <= low <= high, got {(low, high)}")


def chord_along(
    mask: npt.NDArray[np.bool_], centre: npt.NDArray[np.float64], angle: float, step: float = 1.0
) -> tuple[float, float]:
    """The mask's chord through ``centre`` (u, v) at ``angle``: (back, forward) lengths, px.

    Walks both ways from the centre one ``step`` at a time while the pixel is on the
    mask (the connected run through the centre); the chord runs from
    ``centre - back · d`` to ``centre + forward · d`` with ``d = (cos, sin)(angle)``.
    """
    H, W = mask.shape
    direction = np.array([np.cos(angle), np.sin(angle)])
    lengths = []
    for sign in (-1.0, 1.0):
        t = 0.0
        while True:
            u, v = centre + sign * (t + step) * direction
            col, row = int(np.rint(u)), int(np.rint(v))
            if not (0 <= col < W and 0 <= row < H) or not mask[row, col]:
                break
            t += step
        lengths.append(t)
    return lengths[0], lengths[1]


def extent_along(mask: npt.NDArray[np.bool_], centre: npt.NDArray[np.float64], angle: float, step: float = 1.0) -> float:
    """Length of the mask's chord through ``centre`` (u, v) at ``angle``, px."""
    back, forward = chord_along(mask, centre, angle, step)
    return back + forward


def sample_on_mask(
    mask: npt.NDArray[np.bool_], count: int, config: SamplingConfig, rng: np.random.Generator
) -> Rectangles:
    """``count`` rectangles centred on ``mask`` (H, W) pixels (see the module docstring)."""
    rows, cols = np.nonzero(mask)
    if rows.size == 0 or count < 1:
        return Rectangles.empty()
    pick = rng.integers(0, rows.size, size=count)
    centre = np.stack([cols[pick], rows[pick]], axis=1).astype(np.float64)
    angle = rng.uniform(-np.pi / 2, np.pi / 2, size=count)
    guided = rng.random(count) < config.guided_fraction
    margin = rng.uniform(*config.margin_px, size=count)
    random_width = rng.uniform(*config.random_width_px, size=count)
    height = rng.uniform(*config.height_px, size=count)
    width = random_width.copy()
    for i in np.flatnonzero(guided):
        back, forward = chord_along(mask, centre[i], float(angle[i]))
        centre[i] += 0.5 * (forward - back) * np.array([np.cos(angle[i]), np.sin(angle[i])])
        width[i] = back + forward + margin[i]
    return Rectangles(centre, angle, width, height)


def sample_scene(
    segmentation: npt.NDArray[np.integer], config: SamplingConfig, rng: np.random.Generator
) -> tuple[Rectangles, npt.NDArray[np.int32]]:
    """Rectangles on every object of a segmentation (H, W) (0 = background).

    Returns:
        The rectangles and (N,) the object id each was drawn on.
    """
    parts, owners = [], []
    for object_id in np.unique(segmentation):
        if object_id == 0:
            continue
        mask = segmentation == object_id
        if int(mask.sum()) < config.min_mask_pixels:
            continue
        rects = sample_on_mask(mask, config.per_object, config, rng)
        parts.append(rects)
        owners.append(np.full(len(rects), object_id, dtype=np.int32))
    if not parts:
        return Rectangles.empty(), np.zeros(0, dtype=np.int32)
    return Rectangles.concat(parts), np.concatenate(owners)
