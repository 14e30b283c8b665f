"""What the network's two heads output, as arrays (no torch): targets in, rectangles out.

Both heads predict the seed's five parameters as six numbers, the angle as
(sin 2θ, cos 2θ) so that θ and θ + π are the same output (Redmon & Angelova 2015):

- ``direct`` (seed 002 §3.2: the backbone, a 512-unit fully connected layer with
  0.5 dropout, one rectangle per image): ``(x/S, y/S, sin 2θ, cos 2θ, h/S, w/S)``;
- ``grid`` (MultiGrasp, Redmon & Angelova §4.2): a G × G grid over the input, each
  cell a graspability logit and one rectangle whose centre lies in the cell:
  ``(logit, ox, oy, sin 2θ, cos 2θ, h/S, w/S)`` with the centre at
  ``((gx + sigmoid(ox)) · S/G, (gy + sigmoid(oy)) · S/G)``.

S is the input side in pixels.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.cnn.rectangles import Rectangles

HEADS = ("direct", "grid")
DIRECT_OUTPUTS = 6
GRID_OUTPUTS = 7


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
