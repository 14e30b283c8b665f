"""Depth preprocessing: a median that ignores invalid pixels, line-wise hole filling, temporal fusion.

After seed 001 §3.3.1 (a 7×7 median filter, then each horizontal gap filled with the farther of
its two bordering depths; linear interpolation was tried and rejected because it blurs edges) and
seed 003 §3.3 / §4.3 (several captures of a static scene are combined per pixel).

Conventions shared by every function here:

- A depth map is ``(H, W)`` float, metres along the camera z axis. A pixel is *invalid* when its
  value is NaN (or any non-finite value) or ``<= 0``. Outputs are float32 with NaN for invalid.
- No function writes into its input array; outputs never share memory with the input.
- Pixels outside the image count as invalid (windows shrink at the border).

Median that ignores invalid pixels (``median_filter_valid``): the output at a *valid* pixel is
the median of the valid depths inside the ``size × size`` window centred on it. With an even
number n of valid values it is the lower middle one (the (n/2)-th smallest; ``np.nanquantile(...,
method="lower")``), so every output is a depth that occurs in its window: across an object's
edge the filter never invents a depth halfway between object and table. An *invalid* pixel
stays invalid, whatever its window holds: holes are left to the row-wise fill.

Why holes are not closed by the median. Seed 001 §3.3.1 says: "First a median filter was
applied to fill in any tiny holes in the depth map. [...] A median filter of 7x7 size was used
to obtain very smooth depth values, while still preserving edges", and then: "To fix the blank
areas after median filtering, the depth values were interpolated horizontally line-by-line, so
that for each gap in the depth map, the bordering depth value that was further away was used
for all the points in the gap. This leads to strong preservation of edges". So the seed lets the
median close tiny holes. We do not (issue 11, part 2): the holes at object outlines are
occlusion shadows on the table, and a median that fills an invalid pixel from whatever valid
neighbours its window holds writes the *object's* depth into the shadow next to it, so every
near edge grew by up to ``size // 2`` (3) px before the far-side fill ran. Leaving every hole to
:func:`fill_far_side` keeps the edge where the sensor saw it, and costs the seed's tiny holes
nothing that matters: a hole inside a smooth surface gets the farther of its two (already
median-filtered) row neighbours, which is that surface's depth to within its noise.

The fast implementation works on depths quantised to
``quantum`` (1 mm by default, the unit of ``depth.png`` at the default ``depth_scale``): it
equals :func:`median_filter_valid_reference` applied to the quantised depths, hence differs
from the reference on the raw depths by at most ``quantum / 2``. Depths read from a
``depth.png`` at the default scale already lie on the 1 mm grid; for them the two are equal.

Temporal fusion (``temporal_filter``) uses the usual median of the valid readings per pixel
(mean of the two middle ones for an even count, as ``np.nanmedian``), or their mean.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

# Seed 001 §3.3.1: "A median filter of 7x7 size was used".
DEFAULT_MEDIAN_SIZE = 7  # px
# FORMATS.md: depth.png stores millimetres at the default depth_scale of 1000.
DEFAULT_QUANTUM = 1e-3  # m, the fast median's depth grid (error <= quantum / 2)
# Tile side of the fast median: small enough that a tile's depths usually span < 255 quanta,
# large enough that the per-tile Python overhead stays small (measured in bench_depth.py).
MEDIAN_TILE = (128, 160)  # px, rows × columns

FillMode = Literal["far", "linear", "none"]
TemporalMode = Literal["median", "mean"]
FILL_MODES: tuple[str, ...] = ("far", "linear", "none")
TEMPORAL_MODES: tuple[str, ...] = ("median", "mean")

_U8_TOP = 255  # largest uint8 value: a band result equal to it is clipped (ambiguous)
_BAND = _U8_TOP - 1  # quanta resolved by one 8-bit median pass (results 1..254 are exact)
_U16_INVALID = np.iinfo(np.uint16).max  # sentinel of invalid pixels; sorts after every depth
# Largest quantised depth (relative to the frame minimum): keeps _U16_INVALID - base >= 255 for
# every band base, so +inf stand-ins always clip to 255.
_U16_MAX_DEPTH = _U16_INVALID - _U8_TOP - 1
_CV_NATIVE_16U_SIZES = (3, 5)  # cv2.medianBlur takes uint16 images only for these sizes
_ESTIMATE_SIZE = 5  # window of the cheap median estimate that picks a tile's first band
_BASE_SLACK = 16  # quanta below the tile's lowest estimate where its first band starts
_ISOLATION_SIZE = 3  # px, neighbourhood in which an isolated invalid pixel is alone
_F32_EXACT_INTEGERS = float(2**24)  # float32 holds every integer below this exactly


@dataclass(frozen=True)
class DepthFilterConfig:
    """Settings of the depth filter chain: temporal fusion → median → hole filling.

    Attributes:
        median: run the median stage.
        median_size: odd window side in pixels, >= 1; 1 disables the median.
        median_quantum: metres, > 0; depth grid of the fast median (error <= quantum / 2).
        fill: hole filling along rows: ``"far"`` (the farther bordering depth, seed 001),
            ``"linear"`` (interpolation, for comparison) or ``"none"``.
        temporal_mode: per-pixel ``"median"`` or ``"mean"`` of the valid readings when several
            captures are given (seed 003 §4.3).
        temporal_min_count: a pixel needs at least this many valid readings, >= 1.
    """

    median: bool = True
    median_size: int = DEFAULT_MEDIAN_SIZE  # seed 001 §3.3.1: 7×7
    median_quantum: float = DEFAULT_QUANTUM  # FORMATS.md: depth.png unit, 1 mm
    fill: FillMode = "far"  # seed 001 §3.3.1: the bordering depth that is further away
    temporal_mode: TemporalMode = "median"  # seed 003 §4.3 names no statistic; robust choice
    temporal_min_count: int = 1  # seed 003 gives no figure: keep any pixel read at least once

    def __post_init__(self) -> None:
        if not isinstance(self.median, bool):
            raise ValueError(f"median: expected a bool, got {self.median!r}")
        if not _is_int(self.median_size) or self.median_size < 1 or self.median_size % 2 == 0:
            raise ValueError(f"median_size: expected an odd integer >= 1, got {self.median_size!r}")
        if not (_is_number(self.median_quantum) and 0 < self.median_quantum < np.inf):
            raise ValueError(
                f"median_quantum: expected a positive finite number of metres, "
                f"got {self.median_quantum!r}"
            )
        if self.fill not in FILL_MODES:
            raise ValueError(f"fill: expected one of {FILL_MODES}, got {self.fill!r}")
        if self.temporal_mode not in TEMPORAL_MODES:
            raise ValueError(
                f"temporal_mode: expected one of {TEMPORAL_MODES}, got {self.temporal_mode!r}"
            )
        if not _is_int(self.temporal_min_count) or self.temporal_min_count < 1:
            raise ValueError(
                f"temporal_min_count: expected an integer >= 1, got {self.temporal_min_count!r}"
            )


@dataclass(frozen=True, eq=False)
class FilteredDepth:
    """Result of :func:`filter_depth`.

    Attributes:
        depth: (H, W) float32 metres, filtered; NaN where still invalid.
        invalid_mask: (H, W) bool, the invalid mask of the depth that was given (for a stack
            of captures: where the temporal stage found fewer than ``temporal_min_count``
            valid readings).
    """

    depth: npt.NDArray[np.float32]
    invalid_mask: npt.NDArray[np.bool_]


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def invalid_mask(depth: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """(H, W) bool, True where ``depth`` is NaN, non-finite or ``<= 0``."""
    depth = np.asarray(depth)
    with np.errstate(invalid="ignore"):
        return ~(np.isfinite(depth) & (depth > 0))


def _as_depth(depth: npt.ArrayLike, name: str = "depth") -> npt.NDArray[np.float32]:
    """A float32 copy of a (H, W) depth map with NaN at every invalid pixel."""
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise ValueError(f"{name}: expected an (H, W) depth map, got shape {depth.shape}")
    if not np.issubdtype(depth.dtype, np.number) or np.iscomplexobj(depth):
        raise ValueError(f"{name}: expected a real numeric array, got dtype {depth.dtype}")
    out = depth.astype(np.float32, copy=True)
    out[invalid_mask(out)] = np.nan
    return out


def _check_size(size: int) -> None:
    if not _is_int(size) or size < 1 or size % 2 == 0:
        raise ValueError(f"size: expected an odd integer >= 1, got {size!r}")


# --------------------------------------------------------------------------- median


def median_filter_valid_reference(
    depth: npt.ArrayLike, size: int = DEFAULT_MEDIAN_SIZE
) -> npt.NDArray[np.float32]:
    """Straightforward median ignoring invalid pixels: lower median over a NaN-padded window.

    ``np.nanquantile(window, 0.5, method="lower")`` for every valid pixel; invalid pixels stay
    NaN (see the module docstring). Slow (it materialises every window); the specification that
    the fast :func:`median_filter_valid` is tested against.

    Parameters:
        depth: (H, W) float metres; NaN or <= 0 is invalid.
        size: odd window side in pixels.

    Returns:
        (H, W) float32 metres; NaN exactly where ``depth`` is invalid.
    """
    _check_size(size)
    values = _as_depth(depth)
    half = size // 2
    padded = np.pad(values, half, mode="constant", constant_values=np.nan)
    windows = np.lib.stride_tricks.sliding_window_view(padded, (size, size))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows stay NaN
        median = np.nanquantile(windows, 0.5, axis=(2, 3), method="lower")
    median[np.isnan(values)] = np.nan  # holes are left to the fill (module docstring)
    return median.astype(np.float32)


def median_filter_valid(
    depth: npt.ArrayLike,
    size: int = DEFAULT_MEDIAN_SIZE,
    quantum: float = DEFAULT_QUANTUM,
) -> npt.NDArray[np.float32]:
    """``size × size`` median of the valid depths around each valid pixel (module docstring).

    With an even number of valid values the result is the lower middle one, so every output is
    a depth that occurs in its window (no depth halfway across an edge). Invalid pixels stay
    invalid: the median never writes an object's depth into the occlusion hole beside it
    (seed 001 §3.3.1 lets it close tiny holes; the module docstring says why we do not).

    How it is fast: depths are quantised to multiples of ``quantum``. Invalid pixels are
    replaced by -inf or +inf (a checkerboard, and -inf for every isolated dropout; see
    ``_sinks``). A window whose count of -inf pixels is
    exactly ceil(n_invalid / 2) then has the lower median of its valid values as its plain
    median, which ``cv2.medianBlur`` computes on 8-bit images made by the monotone map
    ``clip(v - base, 0, 255)`` per tile (a median commutes with a monotone map, so a result in
    1..254 is exact; other results send the pixel to a pass with another base). This covers
    every fully valid window and most of the others (85 % on the shipped scenes); the
    remaining pixels gather their window and sort it. Only valid pixels are computed. Depth
    ranges wider than about 65 000 quanta fall back to sorting every window.

    Parameters:
        depth: (H, W) float metres; NaN or <= 0 is invalid.
        size: odd window side in pixels; 1 returns the depth with invalid pixels set to NaN.
        quantum: metres, > 0; result error <= quantum / 2 against the unquantised reference.

    Returns:
        (H, W) float32 metres; NaN exactly where ``depth`` is invalid.
    """
    _check_size(size)
    if not (_is_number(quantum) and 0 < quantum < np.inf):
        raise ValueError(f"quantum: expected a positive finite number, got {quantum!r}")
    values = _as_depth(depth)
    if size == 1:
        return values
    return _median_valid_clean(values, size, float(quantum), MEDIAN_TILE)


def _median_valid_clean(
    values: npt.NDArray[np.float32], size: int, quantum: float, tile: tuple[int, int]
) -> npt.NDArray[np.float32]:
    """:func:`median_filter_valid` on a float32 map that has NaN at every invalid pixel."""
    ticks = np.rint(values / np.float32(quantum))  # float32 is exact for integers < 2**24
    valid_inner = ~np.isnan(ticks)
    if not valid_inner.any():
        return values.copy()
    lowest, highest = (
        float(np.fmin.reduce(ticks, axis=None)),
        float(np.fmax.reduce(ticks, axis=None)),
    )
    if highest - lowest > _U16_MAX_DEPTH or highest >= _F32_EXACT_INTEGERS:
        return _median_float_fallback(values, size)
    half = size // 2
    padded_shape = (values.shape[0] + 2 * half, values.shape[1] + 2 * half)
    inner = (slice(half, half + values.shape[0]), slice(half, half + values.shape[1]))
    valid = np.zeros(padded_shape, dtype=bool)
    valid[inner] = valid_inner
    quantised = np.full(padded_shape, _U16_INVALID, dtype=np.uint16)
    ticks -= np.float32(lowest)
    np.copyto(quantised[inner], ticks, casting="unsafe", where=valid_inner)
    median_ticks = _median_quantised(quantised, valid, size, tile)
    median_ticks += np.float32(lowest)  # exact: integers below 2**24
    return np.multiply(median_ticks, quantum, dtype=np.float64).astype(np.float32)


def _window_count(mask: npt.NDArray[np.bool_], size: int) -> npt.NDArray[np.int32]:
    """Number of True pixels in each ``size × size`` window (outside the array counts False)."""
    return cv2.boxFilter(
        mask.view(np.uint8),
        cv2.CV_32S,
        (size, size),
        normalize=False,
        borderType=cv2.BORDER_CONSTANT,
    )


@functools.lru_cache(maxsize=8)
def _checkerboard(shape: tuple[int, int]) -> npt.NDArray[np.bool_]:
    """(H, W) bool, True where row + column is even (read-only, cached)."""
    board = (np.arange(shape[0])[:, None] + np.arange(shape[1])[None, :]) % 2 == 0
    board.setflags(write=False)
    return board


def _sinks(invalid: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The invalid pixels that stand in as -inf (the others stand in as +inf).

    A window's plain median is the lower median of its valid values exactly when
    ceil(n_invalid / 2) of its invalid pixels are sinks. A checkerboard comes close for
    clustered holes; an isolated invalid pixel (no invalid 8-neighbour) is always a sink, so a
    window with one dropout in it comes out exact (measured on the shipped scenes: 85 % of the
    windows with some invalid pixels, against 53 % for the checkerboard alone).
    """
    isolated = _window_count(invalid, _ISOLATION_SIZE) == 1
    return invalid & (_checkerboard(invalid.shape) | isolated)


def _substitute_sinks(
    quantised: npt.NDArray[np.uint16], sink: npt.NDArray[np.bool_]
) -> npt.NDArray[np.uint16]:
    """A copy of ``quantised`` with 0 (<= every valid value) at the sinks; the other invalid
    pixels keep ``_U16_INVALID`` (>= every valid value)."""
    substituted = quantised.copy()
    substituted[sink] = 0
    return substituted


def _median_quantised(
    quantised: npt.NDArray[np.uint16],
    valid: npt.NDArray[np.bool_],
    size: int,
    tile: tuple[int, int],
) -> npt.NDArray[np.float32]:
    """Lower median of the valid pixels of the window around every valid pixel, in quanta.

    Parameters:
        quantised: (H + 2h, W + 2h) uint16, the depth padded by h = size // 2 on each side;
            ``_U16_INVALID`` at invalid and padding pixels.
        valid: (H + 2h, W + 2h) bool.

    Returns:
        (H, W) float32 quanta (exact integers); NaN at every invalid pixel.
    """
    half = size // 2
    inner = (slice(half, quantised.shape[0] - half), slice(half, quantised.shape[1] - half))
    counts = _window_count(valid, size)[inner]
    sink = _sinks(~valid)
    n_sink = _window_count(sink, size)[inner]
    # Plain median exact when n_sink = ceil(n_invalid / 2): 2 n_sink + counts - area in {0, 1}.
    balance = n_sink
    balance *= 2
    balance += counts
    balance -= size * size
    centre_valid = valid[inner]  # its window holds at least the centre: counts >= 1
    by_median = centre_valid & (balance.view(np.uint32) <= 1)
    by_sorting = centre_valid & ~by_median
    out = np.full(counts.shape, np.nan, dtype=np.float32)
    if size in _CV_NATIVE_16U_SIZES:
        median = cv2.medianBlur(_substitute_sinks(quantised, sink), size)
        np.copyto(out, median[inner], where=by_median)
    elif by_median.any():
        _median_by_bands(quantised, valid, sink, by_median, size, tile, out)
    if by_sorting.any():
        out[by_sorting] = _median_by_sorting(quantised, by_sorting, counts, size)
    return out


def _median_by_bands(
    quantised: npt.NDArray[np.uint16],
    valid: npt.NDArray[np.bool_],
    sink: npt.NDArray[np.bool_],
    targets: npt.NDArray[np.bool_],
    size: int,
    tile: tuple[int, int],
    out: npt.NDArray[np.float32],
) -> None:
    """Write the plain window median at every ``targets`` pixel of ``out``, tile by tile.

    The 8-bit image ``clip(v - base, 0, 255)`` has median ``clip(m - base, 0, 255)``: a result
    r in 1..254 gives m = base + r (and r = 0 gives m = 0 when base = 0); r = 0 or 255
    otherwise says m is below or above the band, and the pixel goes to the next band down or up.
    The first base of a tile comes from a cheap 5×5 estimate of its medians.
    """
    half = size // 2
    source = _substitute_sinks(quantised, sink)
    # 5×5 medians with every invalid pixel as +inf: >= the true medians near holes, spikes gone.
    estimate = cv2.medianBlur(quantised, _ESTIMATE_SIZE)
    height, width = out.shape
    tile_rows, tile_cols = tile
    for r0 in range(0, height, tile_rows):
        for c0 in range(0, width, tile_cols):
            r1, c1 = min(r0 + tile_rows, height), min(c0 + tile_cols, width)
            tile_targets = targets[r0:r1, c0:c1]
            if not tile_targets.any():
                continue
            base = int(estimate[r0 + half : r1 + half, c0 + half : c1 + half].min())
            if base == _U16_INVALID:  # nothing but holes nearby: start at the lowest depth
                block = quantised[r0 : r1 + 2 * half, c0 : c1 + 2 * half]
                base = int(block[valid[r0 : r1 + 2 * half, c0 : c1 + 2 * half]].min())
            base = max(base - _BASE_SLACK, 0)
            _resolve_tile(source, tile_targets, (r0, c0), base, size, out[r0:r1, c0:c1])


def _band_median(
    source: npt.NDArray[np.uint16],
    base: int,
    corner: tuple[int, int],
    shape: tuple[int, int],
    size: int,
) -> npt.NDArray[np.uint8]:
    """``medianBlur(clip(source - base, 0, 255))`` for the output block at ``corner``, ``shape``."""
    half = size // 2
    r0, c0 = corner
    block = source[r0 : r0 + shape[0] + 2 * half, c0 : c0 + shape[1] + 2 * half]
    band = cv2.convertScaleAbs(cv2.subtract(block, float(base)))  # both saturate: clip to 0..255
    median = cv2.medianBlur(band, size)
    return median[half : half + shape[0], half : half + shape[1]]


def _resolve_tile(
    source: npt.NDArray[np.uint16],
    targets: npt.NDArray[np.bool_],
    corner: tuple[int, int],
    base: int,
    size: int,
    out: npt.NDArray[np.float32],
) -> None:
    """Run band passes over one tile until every target pixel has its exact median in ``out``."""
    result = _band_median(source, base, corner, targets.shape, size)
    exact = targets & (result >= (0 if base == 0 else 1)) & (result <= _BAND)
    np.copyto(out, result.astype(np.float32) + np.float32(base), where=exact)
    unresolved = targets & ~exact
    if not unresolved.any():
        return
    for step, side in ((-_BAND, 0), (_BAND, _U8_TOP)):
        pending = unresolved & (result == side)
        band_base = base
        while pending.any():
            band_base = max(band_base + step, 0)
            rows, cols = np.nonzero(pending)
            top, left = int(rows.min()), int(cols.min())
            shape = (int(rows.max()) - top + 1, int(cols.max()) - left + 1)
            block = (slice(top, top + shape[0]), slice(left, left + shape[1]))
            band = _band_median(source, band_base, (corner[0] + top, corner[1] + left), shape, size)
            lowest = 0 if band_base == 0 else 1
            found = pending[block] & (band >= lowest) & (band <= _BAND)
            np.copyto(out[block], band.astype(np.float32) + np.float32(band_base), where=found)
            pending[block] &= ~found


def _median_by_sorting(
    padded: npt.NDArray,
    pixels: npt.NDArray[np.bool_],
    counts: npt.NDArray[np.int32],
    size: int,
) -> npt.NDArray:
    """Lower median of the valid values in the windows of the (H, W) ``pixels``, by sorting.

    ``padded`` is the (H + 2h, W + 2h) image with a value that sorts after every valid value
    (``_U16_INVALID`` or NaN) at invalid pixels. Returns (n_pixels,) values of ``padded``'s dtype.
    """
    rows, cols = np.nonzero(pixels)
    windows = np.lib.stride_tricks.sliding_window_view(padded, (size, size))[rows, cols]
    windows = windows.reshape(len(rows), size * size)
    windows.sort(axis=1)
    lower_middle = (counts[rows, cols] - 1) // 2
    return windows[np.arange(len(rows)), lower_middle]


def _median_float_fallback(values: npt.NDArray[np.float32], size: int) -> npt.NDArray[np.float32]:
    """Exact median by sorting the window of every valid pixel, for depth ranges too wide for
    uint16 quanta; invalid pixels stay NaN."""
    half = size // 2
    padded = np.pad(values, half, mode="constant", constant_values=np.nan)
    counts = _window_count(~np.isnan(padded), size)[half:-half, half:-half]
    centre_valid = ~np.isnan(values)
    out = np.full(values.shape, np.nan, dtype=np.float32)
    out[centre_valid] = _median_by_sorting(padded, centre_valid, counts, size)
    return out


# --------------------------------------------------------------------------- hole filling


@dataclass(frozen=True)
class _RowGaps:
    """The gaps (maximal runs of invalid pixels within a row) of a depth map, in raster order.

    Attributes:
        left: (G,) float32 depth just left of each gap; NaN when the gap starts the row.
        right: (G,) float32 depth just right of each gap; NaN when the gap ends the row.
        length: (G,) int, pixels in each gap.
        invalid: (H, W) bool, the gap pixels.
    """

    left: npt.NDArray[np.float32]
    right: npt.NDArray[np.float32]
    length: npt.NDArray[np.intp]
    invalid: npt.NDArray[np.bool_]


def _row_gaps(values: npt.NDArray[np.float32]) -> _RowGaps:
    """Find the row gaps of a float32 map with NaN at invalid pixels."""
    height, width = values.shape
    # One NaN column on each side of every row keeps each gap inside its row.
    framed = np.full((height, width + 2), np.nan, dtype=np.float32)
    framed[:, 1:-1] = values
    invalid = np.isnan(framed)
    invalid[:, 0] = invalid[:, -1] = False
    step = np.diff(invalid.ravel().view(np.int8))
    starts = np.flatnonzero(step == 1) + 1  # first pixel of each gap (flat, framed)
    ends = np.flatnonzero(step == -1) + 1  # first pixel after each gap
    flat = framed.ravel()
    return _RowGaps(
        left=flat[starts - 1], right=flat[ends], length=ends - starts, invalid=invalid[:, 1:-1]
    )


def _fill_far_side_clean(values: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """:func:`fill_far_side` on a float32 map that has NaN at every invalid pixel."""
    gaps = _row_gaps(values)
    out = values.copy()
    # fmax takes the larger depth, or the only one where the other side is NaN.
    out[gaps.invalid] = np.repeat(np.fmax(gaps.left, gaps.right), gaps.length)
    return out


def fill_far_side(depth: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """Fill holes row by row with the farther of the two depths bordering each gap.

    Seed 001 §3.3.1: "for each gap in the depth map, the bordering depth value that was further
    away was used for all the points in the gap", which keeps object edges in place. A gap that
    touches the image border takes its single neighbour; a row without any valid pixel stays NaN.

    Parameters:
        depth: (H, W) float metres; NaN or <= 0 is invalid.

    Returns:
        (H, W) float32 metres; valid input pixels unchanged.
    """
    return _fill_far_side_clean(_as_depth(depth))


def fill_far_side_reference(depth: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """Pure-Python loop version of :func:`fill_far_side` (the test oracle and benchmark baseline)."""
    values = _as_depth(depth)
    out = values.copy()
    height, width = values.shape
    for row in range(height):
        col = 0
        while col < width:
            if not np.isnan(values[row, col]):
                col += 1
                continue
            start = col
            while col < width and np.isnan(values[row, col]):
                col += 1
            left = values[row, start - 1] if start > 0 else np.nan
            right = values[row, col] if col < width else np.nan
            if np.isnan(left):
                fill = right
            elif np.isnan(right):
                fill = left
            else:
                fill = max(left, right)
            for gap_col in range(start, col):
                out[row, gap_col] = fill
    return out


def _fill_linear_clean(values: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """:func:`fill_linear` on a float32 map that has NaN at every invalid pixel."""
    gaps = _row_gaps(values)
    # Position k = 1..length of each gap pixel, and the gap's span length + 1.
    first = np.cumsum(gaps.length) - gaps.length
    position = np.arange(int(gaps.length.sum())) - np.repeat(first, gaps.length) + 1
    span = np.repeat(gaps.length + 1, gaps.length)
    left = np.repeat(gaps.left, gaps.length).astype(np.float64)
    right = np.repeat(gaps.right, gaps.length).astype(np.float64)
    interpolated = left + (right - left) * position / span
    one_side = np.fmax(left, right)  # a gap at the row's end takes its single neighbour
    out = values.copy()
    out[gaps.invalid] = np.where(np.isnan(interpolated), one_side, interpolated)
    return out


def fill_linear(depth: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """Fill holes row by row by linear interpolation between the two bordering depths.

    The alternative seed 001 §3.3.1 tried and rejected (it blurs object edges); kept for
    comparison. A gap that touches the image border takes its single neighbour; a row without
    any valid pixel stays NaN.

    Parameters:
        depth: (H, W) float metres; NaN or <= 0 is invalid.

    Returns:
        (H, W) float32 metres; valid input pixels unchanged.
    """
    return _fill_linear_clean(_as_depth(depth))


# --------------------------------------------------------------------------- temporal


def temporal_filter(
    depths: npt.ArrayLike,
    mode: TemporalMode = "median",
    min_count: int = 1,
) -> npt.NDArray[np.float32]:
    """Combine K captures of a static scene pixel by pixel, using only the valid readings.

    Seed 003 §4.3 extracts the depth several times from a fixed camera to steady it; the
    per-pixel median is robust to outliers, the mean gives the lowest noise (σ/√K).

    Parameters:
        depths: (K, H, W) float metres; NaN or <= 0 is invalid.
        mode: ``"median"`` (mean of the two middle values for an even count) or ``"mean"``.
        min_count: a pixel with fewer valid readings than this is invalid (NaN), 1 <= it <= K.

    Returns:
        (H, W) float32 metres.
    """
    stack = np.asarray(depths)
    if stack.ndim != 3 or stack.shape[0] < 1:
        raise ValueError(f"depths: expected a (K, H, W) stack with K >= 1, got shape {stack.shape}")
    if not np.issubdtype(stack.dtype, np.number) or np.iscomplexobj(stack):
        raise ValueError(f"depths: expected a real numeric array, got dtype {stack.dtype}")
    if mode not in TEMPORAL_MODES:
        raise ValueError(f"mode: expected one of {TEMPORAL_MODES}, got {mode!r}")
    n_captures = stack.shape[0]
    if not _is_int(min_count) or not 1 <= min_count <= n_captures:
        raise ValueError(f"min_count: expected an integer in 1..{n_captures}, got {min_count!r}")
    values = stack.astype(np.float32, copy=True)
    values[invalid_mask(values)] = np.nan
    n_valid = np.count_nonzero(~np.isnan(values), axis=0)
    enough = n_valid >= min_count
    if mode == "mean":
        with np.errstate(invalid="ignore", divide="ignore"):
            combined = np.nansum(values, axis=0, dtype=np.float64) / n_valid
    else:
        values.sort(axis=0)  # NaN sorts last
        lower = np.take_along_axis(values, np.maximum(n_valid - 1, 0)[None] // 2, axis=0)[0]
        upper = np.take_along_axis(values, np.minimum(n_valid // 2, n_captures - 1)[None], axis=0)[
            0
        ]
        combined = 0.5 * (lower.astype(np.float64) + upper)
    return np.where(enough, combined, np.nan).astype(np.float32)


# --------------------------------------------------------------------------- chain


def filter_depth(depth: npt.ArrayLike, config: DepthFilterConfig | None = None) -> FilteredDepth:
    """Run the filter chain: temporal fusion (for a stack) → median → hole filling.

    Parameters:
        depth: (H, W) float metres, or a (K, H, W) stack of captures of a static scene;
            NaN or <= 0 is invalid.
        config: stage settings; ``DepthFilterConfig()`` (the seed figures) by default.

    Returns:
        The filtered depth (float32, NaN where still invalid) and the invalid mask of the
        depth given (of the fused depth, for a stack).
    """
    config = DepthFilterConfig() if config is None else config
    array = np.asarray(depth)
    if array.ndim == 3:
        values = temporal_filter(array, config.temporal_mode, config.temporal_min_count)
    else:
        values = _as_depth(array)
    given_invalid = np.isnan(values)
    if config.median and config.median_size > 1:
        values = _median_valid_clean(values, config.median_size, config.median_quantum, MEDIAN_TILE)
    if config.fill == "far":
        values = _fill_far_side_clean(values)
    elif config.fill == "linear":
        values = _fill_linear_clean(values)
    return FilteredDepth(depth=values, invalid_mask=given_invalid)
