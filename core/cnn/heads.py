"""What the network's two heads output, as arrays (no torch): targets in, rectangles out.

Both heads predict the seed's five parameters as six numbers, the angle as
(sin 2θ, cos 2θ) so that θ and θ + π are the same output (Redmon & Angelova 2015):

- ``direct`` (seed 002 §3.2: the backbone, a 512-unit fully connected layer with
  0.5 dropout, one rectangle per image): ``(x/S, y/S, sin 2θ, cos 2θ, h/S, w/S)``;
- ``grid`` (MultiGrasp, Redmon & Angelova §4.2): a G × G grid over the input, each
  cell a graspability logit and one rectangle whose centre lies in the cell:
  ``(logit, ox, oy, sin 2θ, cos 2θ, h/S, w/S)`` with the centre at
  ``((gx + sigmoid(ox)) · S/G, (gy + sigmoid(oy)) · S/G)``;
- ``dense`` (GG-CNN, Morrison et al. 2018; GR-ConvNet, Kumra et al. 2020): per-pixel maps
  at S/4 × S/4: a quality logit, sin 2θ, cos 2θ, h/S and w/S at every map pixel, the
  rectangle centred on that pixel. Trained on each positive's centre third (GG-CNN's
  "graspable" region); decoded as the quality map's local maxima.

S is the input side in pixels.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.cnn.rectangles import Rectangles

HEADS = ("direct", "grid", "dense")
DIRECT_OUTPUTS = 6
GRID_OUTPUTS = 7
DENSE_OUTPUTS = 5
DENSE_STRIDE = 4  # input px per map pixel
DENSE_CENTRE_FRACTION = 1 / 3  # of a positive's width and height marked graspable (GG-CNN)
DENSE_PEAKS = 64  # local maxima kept per image (as many as the grid head's 8 x 8 cells)


def encode_params(rects: Rectangles, size: int) -> npt.NDArray[np.float32]:
    """(N, 6) ``(x/S, y/S, sin 2θ, cos 2θ, h/S, w/S)`` of input-pixel rectangles."""
    return np.column_stack(
        [
            rects.centre / size,
            np.sin(2 * rects.angle),
            np.cos(2 * rects.angle),
            rects.height / size,
            rects.width / size,
        ]
    ).astype(np.float32)


def decode_params(params: npt.ArrayLike, size: int) -> Rectangles:
    """Input-pixel rectangles of (N, 6) encoded rows (inverse of :func:`encode_params`)."""
    p = np.asarray(params, dtype=np.float64).reshape(-1, 6)
    return Rectangles(
        p[:, :2] * size,
        0.5 * np.arctan2(p[:, 2], p[:, 3]),
        np.abs(p[:, 5]) * size,
        np.abs(p[:, 4]) * size,
    )


def cell_of(rects: Rectangles, size: int, grid: int) -> npt.NDArray[np.intp]:
    """(N,) flat grid cell (gy · G + gx) of each rectangle's centre; −1 outside the input."""
    cell = size / grid
    g = np.floor(rects.centre / cell).astype(np.intp)
    inside = np.all((g >= 0) & (g < grid), axis=1)
    return np.where(inside, g[:, 1] * grid + g[:, 0], -1)


def decode_grid(output: npt.ArrayLike, size: int) -> tuple[Rectangles, npt.NDArray[np.float64]]:
    """All G² rectangles of a grid output (7, G, G) and their (G²,) graspability in [0, 1]."""
    out = np.asarray(output, dtype=np.float64)
    grid = out.shape[-1]
    cell = size / grid
    gy, gx = np.mgrid[0:grid, 0:grid]
    sig = 1.0 / (1.0 + np.exp(-out))
    x = (gx + sig[1]) * cell
    y = (gy + sig[2]) * cell
    rects = Rectangles(
        np.stack([x.ravel(), y.ravel()], axis=1),
        0.5 * np.arctan2(out[3].ravel(), out[4].ravel()),
        np.abs(out[6].ravel()) * size,
        np.abs(out[5].ravel()) * size,
    )
    return rects, sig[0].ravel()


def dense_targets(rects: Rectangles, size: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """(M, M) graspable mask and (4, M, M) ``(sin 2θ, cos 2θ, h/S, w/S)`` maps of input-px positives.

    M = S / ``DENSE_STRIDE``; each positive marks its centre third (``DENSE_CENTRE_FRACTION`` of
    its width and height); where two overlap the later one wins.
    """
    import cv2

    m = size // DENSE_STRIDE
    mask = np.zeros((m, m), dtype=np.float32)
    maps = np.zeros((4, m, m), dtype=np.float32)
    if not len(rects):
        return mask, maps
    shrunk = Rectangles(rects.centre / DENSE_STRIDE, rects.angle, np.maximum(rects.width * DENSE_CENTRE_FRACTION / DENSE_STRIDE, 1.0),
                        np.maximum(rects.height * DENSE_CENTRE_FRACTION / DENSE_STRIDE, 1.0))
    params = encode_params(rects, size)[:, 2:]  # (N, 4) sin, cos, h/S, w/S
    for quad, values in zip(shrunk.corners(), params):
        region = np.zeros((m, m), dtype=np.uint8)
        cv2.fillConvexPoly(region, np.rint(quad - 0.5).astype(np.int32), 1)
        inside = region.astype(bool)
        mask[inside] = 1.0
        maps[:, inside] = values[:, None]
    return mask, maps


def decode_dense(output: npt.ArrayLike, size: int, peaks: int = DENSE_PEAKS) -> tuple[Rectangles, npt.NDArray[np.float64]]:
    """The rectangles at a dense output's (5, M, M) quality peaks (3 × 3 local maxima, at most
    ``peaks``), and their quality in [0, 1]."""
    import cv2

    out = np.asarray(output, dtype=np.float64)
    quality = 1.0 / (1.0 + np.exp(-out[0]))
    local_max = cv2.dilate(quality.astype(np.float32), np.ones((3, 3), np.uint8)) <= quality.astype(np.float32)
    v, u = np.nonzero(local_max)
    order = np.lexsort((u, v, -quality[v, u]))[:peaks]  # best first, ties by position
    v, u = v[order], u[order]
    stride = size / quality.shape[0]
    rects = Rectangles(
        np.stack([(u + 0.5) * stride, (v + 0.5) * stride], axis=1),
        0.5 * np.arctan2(out[1, v, u], out[2, v, u]),
        np.abs(out[4, v, u]) * size,
        np.abs(out[3, v, u]) * size,
    )
    return rects, quality[v, u]
