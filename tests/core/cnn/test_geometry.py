"""Heads' encodings, the RG-D input and its augmentation, mask sampling and the data set's splits."""

from __future__ import annotations

import numpy as np
import pytest

from core.cnn.dataset import split_of
from core.cnn.heads import cell_of, decode_grid, decode_params, encode_params
from core.cnn.preprocess import InputConfig, augment, rgd_input, window_for
from core.cnn.rectangles import Rectangles
from core.cnn.sampling import SamplingConfig, extent_along, sample_on_mask, sample_scene


def _rects(n: int, seed: int, size: float = 128.0) -> Rectangles:
    rng = np.random.default_rng(seed)
    return Rectangles(rng.uniform(0, size, (n, 2)), rng.uniform(-np.pi / 2, np.pi / 2, n), rng.uniform(4, 60, n),
                      rng.uniform(4, 20, n))


def test_direct_encoding_round_trip():
    rects = _rects(30, 0)
    back = decode_params(encode_params(rects, 128), 128)
    np.testing.assert_allclose(back.params(), rects.params(), atol=1e-4)


def test_theta_and_theta_plus_pi_encode_alike():
    a = _rects(5, 1)
    b = Rectangles(a.centre, a.angle + np.pi, a.width, a.height)
    np.testing.assert_allclose(encode_params(a, 128), encode_params(b, 128), atol=1e-6)


def test_grid_decoding_places_centres_in_their_cells():
    grid, size = 4, 64
    out = np.zeros((7, grid, grid))
    out[0, 2, 1] = 5.0  # the best cell: row 2, column 1
    out[1:3] = 0.0  # sigmoid(0) = 0.5: cell centres
    out[3], out[4] = np.sin(2 * 0.3), np.cos(2 * 0.3)
    out[5], out[6] = 10 / size, 30 / size
    rects, quality = decode_grid(out, size)
    best = int(np.argmax(quality))
    np.testing.assert_allclose(rects.centre[best], [(1 + 0.5) * 16, (2 + 0.5) * 16])
    assert rects.angle[best] == pytest.approx(0.3)
    assert rects.width[best] == pytest.approx(30) and rects.height[best] == pytest.approx(10)
    assert cell_of(rects.subset([best]), size, grid)[0] == 2 * grid + 1
    outside = Rectangles(np.array([[-1.0, 5.0]]), np.zeros(1), np.ones(1), np.ones(1))
    assert cell_of(outside, size, grid)[0] == -1


def test_dense_targets_mark_the_centre_third_and_decode_back():
    from core.cnn.heads import decode_dense, dense_targets

    size = 128  # maps are 32 x 32, 4 input px per map pixel
    rect = Rectangles(np.array([[66.0, 42.0]]), np.array([0.3]), np.array([60.0]), np.array([24.0]))
    mask, maps = dense_targets(rect, size)
    v, u = np.nonzero(mask)
    # the centre third: 20 x 8 input px, i.e. about 5 x 2 map pixels around (66, 42) / 4
    assert 6 <= mask.sum() <= 24
    assert abs((u.mean() + 0.5) * 4 - 66) < 4 and abs((v.mean() + 0.5) * 4 - 42) < 4
    np.testing.assert_allclose(maps[:, v, u].T, [[np.sin(0.6), np.cos(0.6), 24 / size, 60 / size]] * len(v), rtol=1e-6)
    out = np.zeros((5, 32, 32))
    out[0] = np.where(mask > 0, 3.0, -3.0)
    out[0, 10, 16] = 6.0  # the peak: map pixel (16, 10), centre (66, 42) in input px
    out[1:] = maps
    rects, quality = decode_dense(out, size)
    np.testing.assert_allclose(rects.centre[0], [66.0, 42.0])
    assert rects.angle[0] == pytest.approx(0.3) and quality[0] == pytest.approx(1 / (1 + np.exp(-6.0)))
    assert rects.width[0] == pytest.approx(60) and rects.height[0] == pytest.approx(24)
    assert len(rects) <= 64 and np.all(np.diff(quality) <= 0)  # at most 64 peaks, best first
    empty_mask, _ = dense_targets(Rectangles.empty(), size)
    assert not empty_mask.any()


def test_rgd_input_replaces_blue_by_depth():
    H, W = 96, 128
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 255, 128, 77
    depth = np.full((H, W), 0.7, np.float32)
    depth[40:56, 56:72] = 0.6  # 10 cm nearer than the table
    depth[0:30, :] = np.nan
    config = InputConfig(input_size=32, crop_fraction=1.0, depth_span=0.2)
    x, window = rgd_input(rgb, depth, config)
    assert x.shape == (3, 32, 32)
    np.testing.assert_allclose(x[0], 1.0)
    np.testing.assert_allclose(x[1], 128 / 255, atol=1e-6)
    assert x[2].max() == pytest.approx(1.0)  # 0.5 + 0.1 / 0.2: the near block
    assert np.median(x[2]) == pytest.approx(0.5)  # the table and the invalid rows
    assert window.size == 96 and window.u0 == 16
    with pytest.raises(ValueError, match="depth"):
        rgd_input(rgb, depth[:50], config)


def test_window_moves_rectangles_both_ways():
    window = window_for((480, 640), InputConfig())
    rects = _rects(10, 2, 300)
    np.testing.assert_allclose(window.to_image(window.to_input(rects)).params(), rects.params(), atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_augment_moves_rectangles_with_the_picture(seed: int):
    # A bright bar along a rectangle's closing axis: after the warp, the bar's pixels
    # still lie on the moved rectangle's axis.
    S = 64
    image = np.zeros((3, S, S), np.float32)
    rect = Rectangles(np.array([[30.0, 26.0]]), np.array([0.4]), np.array([24.0]), np.array([4.0]))
    for t in np.linspace(-10, 10, 41):
        u = 30 + t * np.cos(0.4)
        v = 26 + t * np.sin(0.4)
        image[:, round(v), round(u)] = 1.0
    warped, (moved,) = augment(image, [rect], np.random.default_rng(seed), max_shift=0.1)
    rows, cols = np.nonzero(warped[0] > 0.3)
    offsets = np.stack([cols, rows], axis=1) - moved.centre[0]
    along = offsets @ np.array([np.cos(moved.angle[0]), np.sin(moved.angle[0])])
    across = offsets @ np.array([-np.sin(moved.angle[0]), np.cos(moved.angle[0])])
    assert np.abs(across).max() < 1.6
    assert np.abs(along).max() < 12.5
    assert moved.width[0] == 24.0 and moved.height[0] == 4.0


def test_guided_rectangles_span_the_mask_chord():
    mask = np.zeros((60, 80), bool)
    mask[20:40, 10:50] = True  # 40 px wide, 20 px tall
    assert extent_along(mask, np.array([30.0, 30.0]), 0.0) == pytest.approx(39)
    config = SamplingConfig(guided_fraction=1.0, margin_px=(10.0, 10.0))
    rects = sample_on_mask(mask, 50, config, np.random.default_rng(0))
    # Every guided rectangle is centred on its chord: the two ends are equally far outside the mask.
    for i in range(len(rects)):
        d = np.array([np.cos(rects.angle[i]), np.sin(rects.angle[i])])
        for sign in (-1, 1):
            end = rects.centre[i] + sign * (rects.width[i] / 2 - 5 - 1.5) * d
            col, row = np.rint(end).astype(int)
            assert mask[row, col], (i, sign)
            end = rects.centre[i] + sign * (rects.width[i] / 2 - 5 + 1.5) * d
            col, row = np.rint(end).astype(int)
            assert not (0 <= row < 60 and 0 <= col < 80 and mask[row, col]), (i, sign)


def test_scene_sampling_is_seeded_and_skips_small_objects():
    seg = np.zeros((60, 80), np.int32)
    seg[10:30, 10:30] = 1
    seg[50:52, 70:72] = 2  # 4 pixels: too small
    config = SamplingConfig(per_object=7)
    a, owners = sample_scene(seg, config, np.random.default_rng(5))
    b, _ = sample_scene(seg, config, np.random.default_rng(5))
    assert len(a) == 7 and set(owners.tolist()) == {1}
    np.testing.assert_array_equal(a.params(), b.params())


def test_split_holds_out_objects_before_scenes():
    held = next(f"obj_{i}" for i in range(100) if split_of("x", (f"obj_{i}",)) == "test_object")
    kept = next(f"obj_{i}" for i in range(100) if split_of("x", (f"obj_{i}",)) != "test_object")
    assert split_of("any_scene", (kept, held)) == "test_object"
    scenes = [f"single_{i:03d}" for i in range(300)]
    splits = [split_of(s, (kept,)) for s in scenes]
    assert {"train", "test_image"} <= set(splits)
    assert splits == [split_of(s, (kept,)) for s in scenes]
