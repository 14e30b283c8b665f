"""RG-D network input (seed 002 §3.3: the blue channel replaced by depth) and its pixel frame.

The network sees a square window of the image, resized to ``input_size``:

- the window is centred on the image and ``crop_fraction`` of its shorter side
  wide (320 px of the generator's 640×480 images, where the 30 cm workspace
  spans about 330 px; the real Cornell images also centre their object);
- channels 0 and 1 are red and green, scaled to [0, 1];
- channel 2 is depth relative to the window's median depth (mostly the table):
  ``clip(0.5 + (median − depth) / depth_span, 0, 1)``, so things nearer than the
  table are brighter; invalid pixels get the median (0.5).

Rectangles move between image pixels and input pixels by the window's offset and
scale (angles are unchanged: the scale is uniform).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from core.cnn.rectangles import Rectangles


@dataclass(frozen=True)
class InputConfig:
    """The network input.

    Attributes:
        input_size: side of the square input, px.
        crop_fraction: window side as a fraction of the image's shorter side.
        depth_span: depth range mapped onto the depth channel's [0, 0.5], m.
    """

    input_size: int = 128
    crop_fraction: float = 2.0 / 3.0
    depth_span: float = 0.2

    def __post_init__(self) -> None:
        if self.input_size < 16 or self.input_size % 16:
            raise ValueError(f"InputConfig.input_size: expected a multiple of 16, >= 16, got {self.input_size}")
        if not 0.0 < self.crop_fraction <= 1.0:
            raise ValueError(f"InputConfig.crop_fraction: expected (0, 1], got {self.crop_fraction}")
        if not self.depth_span > 0:
            raise ValueError(f"InputConfig.depth_span: expected > 0 m, got {self.depth_span}")


@dataclass(frozen=True)
class Window:
    """The square image window the network sees.

    Attributes:
        u0: left edge, image px.
        v0: top edge, image px.
        size: side, image px.
        scale: input px per image px.
    """

    u0: float
    v0: float
    size: float
    scale: float

    def to_input(self, rects: Rectangles) -> Rectangles:
        """Image-pixel rectangles in input pixels."""
        offset = np.array([self.u0, self.v0])
        return Rectangles((rects.centre - offset) * self.scale, rects.angle, rects.width * self.scale, rects.height * self.scale)

    def to_image(self, rects: Rectangles) -> Rectangles:
        """Input-pixel rectangles in image pixels."""
        offset = np.array([self.u0, self.v0])
        return Rectangles(rects.centre / self.scale + offset, rects.angle, rects.width / self.scale, rects.height / self.scale)


def window_for(shape: tuple[int, int], config: InputConfig) -> Window:
    """The centred window of an (H, W) image."""
    H, W = shape
    size = int(np.rint(min(H, W) * config.crop_fraction))
    u0 = (W - size) // 2
    v0 = (H - size) // 2
    return Window(float(u0), float(v0), float(size), config.input_size / size)


def rgd_input(
    rgb: npt.NDArray[np.uint8], depth: npt.NDArray[np.floating], config: InputConfig
) -> tuple[npt.NDArray[np.float32], Window]:
    """The (3, S, S) float32 RG-D input of an image and the window it came from.

    Args:
        rgb: (H, W, 3) uint8.
        depth: (H, W) depth, m; NaN or 0 = no reading.
        config: the input's size and scaling.

    Raises:
        ValueError: the depth image is not the RGB image's size.
    """
    if depth.shape != rgb.shape[:2]:
        raise ValueError(f"depth: expected the RGB image's size {rgb.shape[:2]}, got {depth.shape}")
    window = window_for(depth.shape, config)
    u0, v0, size = int(window.u0), int(window.v0), int(window.size)
    S = config.input_size
    stacked = np.empty((size, size, 3), dtype=np.float32)  # R, G, D written in place (no stacking copy)
    np.divide(rgb[v0 : v0 + size, u0 : u0 + size, :2], np.float32(255.0), out=stacked[..., :2])
    d = np.asarray(depth[v0 : v0 + size, u0 : u0 + size], dtype=np.float32)
    ok = np.isfinite(d) & (d > 0)
    median = float(np.median(d[ok])) if ok.any() else 1.0
    d = np.where(ok, d, median)
    stacked[..., 2] = np.clip(0.5 + (median - d) / config.depth_span, 0.0, 1.0)
    resized = cv2.resize(stacked, (S, S), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(resized.transpose(2, 0, 1)), window


def augment(
    image: npt.NDArray[np.float32], rects: list[Rectangles], rng: np.random.Generator,
    max_shift: float = 0.1, flip: bool = True,
) -> tuple[npt.NDArray[np.float32], list[Rectangles]]:
    """A random rotation (any angle), shift and mirror of an input and its rectangles.

    Args:
        image: (3, S, S) input.
        rects: rectangle sets in input px (e.g. positives, negatives), moved alike.
        rng: the random stream.
        max_shift: largest shift, as a fraction of S.
        flip: also mirror left-right with probability 1/2.
    """
    S = image.shape[1]
    angle_deg = float(rng.uniform(-180.0, 180.0))
    shift = rng.uniform(-max_shift, max_shift, size=2) * S
    centre = ((S - 1) / 2.0, (S - 1) / 2.0)
    # cv2's positive angle turns the picture counter-clockwise on screen, i.e. by
    # -angle in the image frame (v down).
    M = cv2.getRotationMatrix2D(centre, angle_deg, 1.0)
    M[:, 2] += shift
    mirror = bool(flip and rng.random() < 0.5)
    if mirror:
        M = np.array([[-1.0, 0.0, S - 1.0], [0.0, 1.0, 0.0]]) @ np.vstack([M, [0.0, 0.0, 1.0]])
    hwc = image.transpose(1, 2, 0)
    warped = cv2.warpAffine(hwc, M, (S, S), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    out_rects = []
    for r in rects:
        centre_out = r.centre @ M[:, :2].T + M[:, 2]
        direction = np.stack([np.cos(r.angle), np.sin(r.angle)], axis=1) @ M[:, :2].T
        out_rects.append(Rectangles(centre_out, np.arctan2(direction[:, 1], direction[:, 0]), r.width, r.height))
    return np.ascontiguousarray(warped.transpose(2, 0, 1)), out_rects
