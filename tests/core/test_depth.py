"""Tests of core.depth: the median that ignores invalid pixels, hole filling, temporal fusion."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.depth import (
    DepthFilterConfig,
    FilteredDepth,
    _median_valid_clean,
    fill_far_side,
    fill_far_side_reference,
    fill_linear,
    filter_depth,
    invalid_mask,
    median_filter_valid,
    median_filter_valid_reference,
    temporal_filter,
)

MM = 1e-3  # m
NEAR, FAR = 0.5, 0.8  # m, object and table depths of the synthetic step edge


def mm_grid(ticks: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """Depths in metres that lie exactly on the 1 mm grid (as depth.png gives them)."""
    return (np.asarray(ticks, dtype=np.float64) / 1000.0).astype(np.float32)


def random_depth(
    seed: int, shape: tuple[int, int], span_mm: int, hole_fraction: float
) -> npt.NDArray[np.float32]:
    """A mm-grid depth map: a ramp plus noise within ``span_mm``, with random holes and blobs."""
    rng = np.random.default_rng(seed)
    height, width = shape
    ramp = np.linspace(0, span_mm, width)[None, :] * rng.uniform(0, 1) + 400
    noise = rng.integers(0, max(span_mm // 4, 1), shape)
    step = np.where(
        np.arange(width)[None, :] > rng.integers(0, width + 1), rng.integers(0, span_mm + 1), 0
    )
    depth = mm_grid(np.round(ramp + noise + step))
    invalid = rng.random(shape) < hole_fraction
    for _ in range(int(rng.integers(0, 3))):
        r, c = rng.integers(0, height), rng.integers(0, width)
        invalid[r : r + int(rng.integers(1, 8)), c : c + int(rng.integers(1, 8))] = True
    depth[invalid] = np.nan if rng.random() < 0.5 else 0.0  # both spell "invalid"
    return depth


def step_edge(
    shape: tuple[int, int] = (30, 60), edge_col: int = 30, near_left: bool = True
) -> npt.NDArray[np.float32]:
    """Object (NEAR) on one side of a vertical edge at ``edge_col``, table (FAR) on the other."""
    depth = np.full(shape, FAR if near_left else NEAR, dtype=np.float32)
    depth[:, :edge_col] = NEAR if near_left else FAR
    return depth


# --------------------------------------------------------------------------- median


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    height=st.integers(1, 28),
    width=st.integers(1, 28),
    span_mm=st.sampled_from([3, 40, 300, 1500]),
    hole_fraction=st.sampled_from([0.0, 0.02, 0.2, 0.6, 0.95]),
    size=st.sampled_from([1, 3, 5, 7, 9]),
    tile_rows=st.integers(1, 12),
    tile_cols=st.integers(1, 12),
)
def test_fast_median_equals_reference_on_random_masks(
    seed: int,
    height: int,
    width: int,
    span_mm: int,
    hole_fraction: float,
    size: int,
    tile_rows: int,
    tile_cols: int,
) -> None:
    depth = random_depth(seed, (height, width), span_mm, hole_fraction)
    expected = median_filter_valid_reference(depth, size)
    fast = median_filter_valid(depth, size)
    assert np.array_equal(fast, expected, equal_nan=True)
    # Holes stay holes in both, and every valid pixel gets a value (its own window is never empty).
    np.testing.assert_array_equal(np.isnan(fast), invalid_mask(depth))
    np.testing.assert_array_equal(np.isnan(expected), invalid_mask(depth))
    if size > 1:  # small tiles exercise the tile seams and the extra band passes
        values = np.where(invalid_mask(depth), np.nan, depth).astype(np.float32)
        tiled = _median_valid_clean(values, size, MM, (tile_rows, tile_cols))
        assert np.array_equal(tiled, expected, equal_nan=True)


def test_fast_median_equals_reference_on_a_larger_frame_with_far_background() -> None:
    depth = random_depth(7, (90, 120), 300, 0.05)
    depth[:20, :] = mm_grid(np.full((20, 120), 2600))  # a far wall: medians span many bands
    depth[40:44, 50:53] = mm_grid(300)  # a near spike blob
    expected = median_filter_valid_reference(depth, 7)
    assert np.array_equal(median_filter_valid(depth, 7), expected, equal_nan=True)


def test_fast_median_error_is_at_most_half_a_quantum_off_grid() -> None:
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.4, 1.2, (25, 31)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = np.nan
    for quantum in (1e-3, 4e-3):
        fast = median_filter_valid(depth, 7, quantum=quantum)
        reference = median_filter_valid_reference(depth, 7)
        assert np.array_equal(np.isnan(fast), np.isnan(reference))
        assert np.nanmax(np.abs(fast - reference)) <= quantum / 2 + 1e-6


@pytest.mark.parametrize("far_mm", [65_000, 65_779, 65_780, 80_000])
def test_median_over_the_widest_ranges_is_still_exact(far_mm: int) -> None:
    # 65_779 mm is the widest range the uint16 fast path takes (65_279 quanta above 500 mm);
    # wider ranges use the exact float fallback.
    rng = np.random.default_rng(far_mm)
    depth = rng.choice(mm_grid([500, 700, far_mm - 300, far_mm]), size=(15, 17))
    depth[rng.random(depth.shape) < 0.3] = np.nan
    expected = median_filter_valid_reference(depth, 7)
    assert np.array_equal(median_filter_valid(depth, 7), expected, equal_nan=True)


def test_median_of_an_even_count_is_the_lower_middle_and_windows_shrink_at_the_border() -> None:
    depth = mm_grid([[1000, 2000, 3000, 4000]])
    # Windows (3 × 3, clipped): {1,2}, {1,2,3}, {2,3,4}, {3,4} metres.
    assert median_filter_valid(depth, 3).tolist() == mm_grid([[1000, 2000, 3000, 3000]]).tolist()
    assert (
        median_filter_valid_reference(depth, 3).tolist()
        == mm_grid([[1000, 2000, 3000, 3000]]).tolist()
    )


def test_median_removes_isolated_spikes_and_keeps_a_straight_edge_in_place() -> None:
    clean = step_edge((40, 60), edge_col=30)
    spiky = clean.copy()
    spikes = [
        (5, 5, 0.2),
        (5, 28, 1.9),
        (12, 31, 0.25),
        (20, 29, 2.5),
        (30, 45, 0.1),
        (35, 10, 3.0),
    ]
    for row, col, value in spikes:
        spiky[row, col] = value
    filtered = median_filter_valid(spiky, 7)
    np.testing.assert_array_equal(filtered, clean)
    # The same with a horizontal edge and a few holes next to it.
    clean_h = step_edge((60, 40), edge_col=25).T.copy()
    holey = clean_h.copy()
    holey[24, 10] = holey[26, 20] = holey[10, 5] = np.nan
    holey[33, 40] = 0.05
    holes = np.isnan(holey)
    np.testing.assert_array_equal(median_filter_valid(holey, 7), np.where(holes, np.nan, clean_h))
    np.testing.assert_array_equal(filter_depth(holey).depth, clean_h)  # the fill closes them


def test_median_leaves_every_hole_invalid_small_or_large() -> None:
    depth = np.full((40, 40), FAR, dtype=np.float32)
    depth[5:7, 5:7] = np.nan  # 2 × 2 hole: every window still sees valid pixels
    depth[15:35, 15:35] = np.nan  # 20 × 20 hole
    depth[2, 30] = 0.0  # an isolated dropout
    holes = invalid_mask(depth)
    for filtered in (median_filter_valid(depth, 7), median_filter_valid_reference(depth, 7)):
        np.testing.assert_array_equal(np.isnan(filtered), holes)
        assert np.all(filtered[~holes] == np.float32(FAR))


def test_median_of_a_pixel_next_to_a_hole_uses_only_valid_neighbours() -> None:
    # Row: 500 510 520 [hole] 900 (mm); 3 × 3 windows shrink at the border.
    depth = mm_grid([[500, 510, 520, 0, 900]])
    expected = np.array([[500, 510, 510, np.nan, 900]]) / 1000.0
    for median in (median_filter_valid(depth, 3), median_filter_valid_reference(depth, 3)):
        np.testing.assert_array_equal(median, expected.astype(np.float32))


def test_median_size_one_only_normalises_invalid_pixels() -> None:
    depth = mm_grid([[500, 0, 700], [-3, 800, 900]])
    depth[0, 2] = np.inf
    out = median_filter_valid(depth, 1)
    np.testing.assert_array_equal(out, np.where(invalid_mask(depth), np.nan, depth))


@pytest.mark.parametrize("size", [0, 2, -3, 7.0, True])
def test_median_rejects_a_bad_size(size: object) -> None:
    with pytest.raises(ValueError, match="size"):
        median_filter_valid(np.ones((5, 5), np.float32), size)  # type: ignore[arg-type]


def test_median_rejects_a_depth_that_is_not_2d() -> None:
    with pytest.raises(ValueError, match="depth"):
        median_filter_valid(np.ones((2, 5, 5), np.float32))


# --------------------------------------------------------------------------- hole filling


@pytest.mark.parametrize("near_left", [True, False])
def test_step_edge_with_a_hole_keeps_the_far_side_depth_across_the_hole(near_left: bool) -> None:
    depth = step_edge((30, 60), edge_col=30, near_left=near_left)
    hole = slice(24, 37)  # straddles the edge, wider than the median can close
    depth[:, hole] = np.nan
    near_side = slice(0, 24) if near_left else slice(37, 60)
    filled = fill_far_side(depth)
    assert np.all(filled[:, hole] == np.float32(FAR))
    np.testing.assert_array_equal(filled[:, near_side], depth[:, near_side])
    # The whole chain: the median leaves the hole alone, the far fill gives all of it the far
    # side's depth, so the edge stays where the hole begins.
    chain = filter_depth(depth).depth
    assert not np.isnan(chain).any()
    assert np.all(chain[:, hole] == np.float32(FAR))
    assert np.all(chain[:, near_side] == np.float32(NEAR))
    # Linear interpolation, for comparison, puts depths between the two sides into the hole.
    linear = fill_linear(depth)[:, hole]
    assert np.any((linear > NEAR + 0.01) & (linear < FAR - 0.01))


@pytest.mark.parametrize("hole_width", [1, 2, 3, 4, 6, 9])
@pytest.mark.parametrize("object_left", [True, False])
def test_object_hole_table_row_keeps_its_edge_through_the_chain(
    hole_width: int, object_left: bool
) -> None:
    # object | occlusion hole | table (or mirrored): the hole takes the table's depth and the
    # object ends exactly where it ended, for holes narrower and wider than the 7×7 window.
    width, edge = 40, 15
    row = np.full(width, FAR, dtype=np.float32)
    row[:edge] = NEAR
    row[edge : edge + hole_width] = np.nan
    if not object_left:
        row = row[::-1].copy()
    for depth in (row[None, :], np.repeat(row[None, :], 9, axis=0)):  # one row, and a band
        chain = filter_depth(depth).depth
        object_cols = np.flatnonzero(row == np.float32(NEAR))
        for out in chain:
            np.testing.assert_array_equal(np.flatnonzero(out == np.float32(NEAR)), object_cols)
            assert np.all(out[np.isnan(row)] == np.float32(FAR))
            assert np.all((out == np.float32(NEAR)) | (out == np.float32(FAR)))


def test_object_with_a_stereo_shadow_keeps_its_extent_in_2d() -> None:
    # A noisy box on a noisy table, a shadow band of 2..5 px right of it (slowly varying, as a
    # stereo shadow does) and a few dropouts: after the chain the box covers no pixel it did not
    # cover, and away from its corners every row's right edge is exactly where it was.
    rng = np.random.default_rng(21)
    height, width = 60, 80
    top, bottom, left, right = 10, 50, 20, 45  # box rows [top, bottom), columns [left, right)
    table = np.round(800 + rng.integers(-2, 3, (height, width)))
    box = np.round(500 + rng.integers(-2, 3, (height, width)))
    is_box = np.zeros((height, width), bool)
    is_box[top:bottom, left:right] = True
    depth = mm_grid(np.where(is_box, box, table))
    shadow_width = 2 + (np.arange(height) // 8) % 4  # 2, 3, 4, 5, 2, ... px
    for r in range(top, bottom):
        depth[r, right : right + shadow_width[r]] = np.nan
    depth[30, 5] = depth[40, 70] = depth[25, 30] = np.nan  # dropouts on table and box
    chain = filter_depth(depth).depth
    assert not np.isnan(chain).any()
    near = chain < np.float32(0.65)
    assert not (near & ~is_box).any()  # the box grew nowhere
    half = DepthFilterConfig().median_size // 2
    for r in range(top + half, bottom - half):
        assert np.flatnonzero(near[r]).max() == right - 1, f"row {r}"
        shadow = slice(right, right + shadow_width[r])
        assert np.all(chain[r, shadow] > np.float32(0.79)), f"row {r}: shadow not table depth"


def test_far_fill_of_gaps_at_the_border_and_of_empty_rows() -> None:
    depth = np.array(
        [
            [np.nan, np.nan, 0.6, np.nan, 0.9, np.nan],
            [np.nan, np.nan, np.nan, np.nan, np.nan, np.nan],
            [0.7, 0.0, -1.0, 0.5, 0.5, np.inf],
        ],
        dtype=np.float32,
    )
    expected = np.array(
        [
            [0.6, 0.6, 0.6, 0.9, 0.9, 0.9],
            [np.nan] * 6,
            [0.7, 0.7, 0.7, 0.5, 0.5, 0.5],
        ],
        dtype=np.float32,
    )
    np.testing.assert_array_equal(fill_far_side(depth), expected)
    np.testing.assert_array_equal(fill_far_side_reference(depth), expected)


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    height=st.integers(1, 12),
    width=st.integers(1, 40),
    hole_fraction=st.floats(0.0, 1.0),
)
def test_fast_fills_equal_their_oracles(
    seed: int, height: int, width: int, hole_fraction: float
) -> None:
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.3, 1.5, (height, width)).astype(np.float32)
    depth[rng.random(depth.shape) < hole_fraction] = np.nan
    np.testing.assert_array_equal(fill_far_side(depth), fill_far_side_reference(depth))
    linear = fill_linear(depth)
    for row in range(height):
        valid = ~np.isnan(depth[row])
        if not valid.any():
            assert np.isnan(linear[row]).all()
            continue
        columns = np.flatnonzero(valid)
        expected = np.interp(np.arange(width), columns, depth[row, valid].astype(np.float64))
        np.testing.assert_allclose(linear[row], expected, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(linear[row, valid], depth[row, valid])


# --------------------------------------------------------------------------- temporal


@pytest.mark.parametrize(("mode", "low", "high"), [("mean", 0.85, 1.15), ("median", 0.85, 1.45)])
def test_temporal_noise_falls_roughly_as_one_over_sqrt_k(
    mode: str, low: float, high: float
) -> None:
    rng = np.random.default_rng(11)
    truth, sigma = 0.7, 0.002  # m
    shape = (64, 64)
    deviation = {}
    for k in (1, 4, 16):
        captures = truth + sigma * rng.standard_normal((k, *shape))
        fused = temporal_filter(captures, mode=mode)  # type: ignore[arg-type]
        deviation[k] = float(np.std(fused.astype(np.float64) - truth))
    assert deviation[1] == pytest.approx(sigma, rel=0.05)
    for k in (4, 16):
        assert low <= deviation[k] / deviation[1] * np.sqrt(k) <= high


def test_temporal_filter_uses_only_valid_readings_and_the_minimum_count() -> None:
    stack = np.array(
        [
            [[0.5, np.nan, 0.7, 0.0]],
            [[0.6, np.nan, np.nan, 0.9]],
            [[0.8, 0.4, np.nan, -1.0]],
            [[0.9, 0.3, np.nan, np.inf]],
        ],
        dtype=np.float32,
    )
    median = temporal_filter(stack, "median", min_count=1)
    np.testing.assert_allclose(median, [[0.7, 0.35, 0.7, 0.9]], rtol=1e-6)
    mean = temporal_filter(stack, "mean", min_count=2)
    np.testing.assert_allclose(mean, [[0.7, 0.35, np.nan, np.nan]], rtol=1e-6)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 7), min_count=st.integers(1, 7))
def test_temporal_median_and_mean_equal_nan_statistics(seed: int, k: int, min_count: int) -> None:
    min_count = min(min_count, k)
    rng = np.random.default_rng(seed)
    stack = rng.uniform(0.3, 1.5, (k, 6, 7)).astype(np.float32)
    stack[rng.random(stack.shape) < 0.3] = np.nan
    enough = np.count_nonzero(~np.isnan(stack), axis=0) >= min_count
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN pixels
        expected_median = np.where(enough, np.nanmedian(stack.astype(np.float64), axis=0), np.nan)
        expected_mean = np.where(enough, np.nanmean(stack.astype(np.float64), axis=0), np.nan)
    np.testing.assert_allclose(
        temporal_filter(stack, "median", min_count), expected_median, rtol=1e-6
    )
    np.testing.assert_allclose(temporal_filter(stack, "mean", min_count), expected_mean, rtol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mode": "max"}, "mode"),
        ({"min_count": 0}, "min_count"),
        ({"min_count": 4}, "min_count"),
        ({"min_count": 1.5}, "min_count"),
    ],
)
def test_temporal_filter_rejects_bad_arguments(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        temporal_filter(np.ones((3, 4, 4), np.float32), **kwargs)  # type: ignore[arg-type]


def test_temporal_filter_rejects_a_single_frame() -> None:
    with pytest.raises(ValueError, match="depths"):
        temporal_filter(np.ones((4, 4), np.float32))


# --------------------------------------------------------------------------- chain


def test_filter_depth_keeps_the_invalid_mask_it_was_given() -> None:
    depth = random_depth(5, (40, 50), 60, 0.3)
    depth[0, 0], depth[1, 1], depth[2, 2] = np.inf, -0.2, 0.0
    given_invalid = invalid_mask(depth)
    result = filter_depth(depth)
    assert isinstance(result, FilteredDepth)
    np.testing.assert_array_equal(result.invalid_mask, given_invalid)
    assert result.depth.dtype == np.float32
    assert not np.isnan(result.depth).any()  # every row has valid pixels, so all get filled
    # Valid pixels hold the median, holes the filled median.
    np.testing.assert_array_equal(result.depth, fill_far_side(median_filter_valid(depth, 7)))


def test_filter_depth_stages_follow_the_config() -> None:
    depth = random_depth(6, (30, 40), 60, 0.3)
    none = filter_depth(depth, DepthFilterConfig(median=False, fill="none")).depth
    np.testing.assert_array_equal(none, np.where(invalid_mask(depth), np.nan, depth))
    np.testing.assert_array_equal(
        filter_depth(depth, DepthFilterConfig(median_size=1)).depth, fill_far_side(depth)
    )
    np.testing.assert_array_equal(
        filter_depth(depth, DepthFilterConfig(median_size=5, fill="linear")).depth,
        fill_linear(median_filter_valid(depth, 5)),
    )


def test_filter_depth_of_a_stack_fuses_the_captures_first() -> None:
    rng = np.random.default_rng(8)
    stack = (0.7 + 0.002 * rng.standard_normal((5, 30, 40))).astype(np.float32)
    stack[rng.random(stack.shape) < 0.4] = np.nan
    config = DepthFilterConfig(temporal_mode="mean", temporal_min_count=3)
    fused = temporal_filter(stack, "mean", min_count=3)
    result = filter_depth(stack, config)
    np.testing.assert_array_equal(result.invalid_mask, np.isnan(fused))
    np.testing.assert_array_equal(result.depth, fill_far_side(median_filter_valid(fused, 7)))


def test_no_filter_writes_into_its_input() -> None:
    depth = random_depth(9, (30, 40), 80, 0.2)
    stack = np.stack([depth, depth + np.float32(0.001), depth])
    for array in (depth, stack):
        array.setflags(write=False)
    snapshot, stack_snapshot = depth.copy(), stack.copy()
    outputs = [
        median_filter_valid(depth),
        median_filter_valid(depth, 3),
        median_filter_valid(depth, 1),
        median_filter_valid_reference(depth),
        fill_far_side(depth),
        fill_far_side_reference(depth),
        fill_linear(depth),
        temporal_filter(stack),
        temporal_filter(stack, "mean"),
        filter_depth(depth).depth,
        filter_depth(depth, DepthFilterConfig(median=False, fill="none")).depth,
        filter_depth(stack).depth,
    ]
    np.testing.assert_array_equal(depth, snapshot)
    np.testing.assert_array_equal(stack, stack_snapshot)
    for out in outputs:
        assert out.flags.writeable
        assert not np.shares_memory(out, depth) and not np.shares_memory(out, stack)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("median", "yes"),
        ("median_size", 0),
        ("median_size", 4),
        ("median_size", 7.0),
        ("median_size", True),
        ("median_quantum", 0.0),
        ("median_quantum", -1e-3),
        ("median_quantum", float("nan")),
        ("median_quantum", float("inf")),
        ("fill", "nearest"),
        ("temporal_mode", "max"),
        ("temporal_min_count", 0),
        ("temporal_min_count", 2.0),
    ],
)
def test_config_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        DepthFilterConfig(**{field: value})  # type: ignore[arg-type]


def test_config_defaults_are_the_seed_figures() -> None:
    config = DepthFilterConfig()
    assert (config.median, config.median_size, config.fill) == (True, 7, "far")
    assert config.median_quantum == pytest.approx(1e-3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.median_size = 5  # type: ignore[misc]
