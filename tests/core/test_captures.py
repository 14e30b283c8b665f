"""Multi-capture depth (seed 003 §4.3): the mode filter, fusion, reading and writing captures."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.captures import capture_files, fuse_captures, load_captures, save_captures, temporal_mode
from core.errors import FieldError

SHAPE = (24, 32)


def noisy_constant(k: int, depth: float = 0.7, sigma: float = 0.0025, seed: int = 0) -> np.ndarray:
    """K captures of a constant depth with zero-mean noise (about ±5 mm, seed 003 Fig. 18)."""
    rng = np.random.default_rng(seed)
    return depth + rng.normal(0.0, sigma, size=(k, *SHAPE))


@pytest.mark.parametrize("fusion", ["median", "mean", "mode"])
def test_constant_depth_with_zero_mean_noise_filters_back_to_the_constant(fusion: str):
    fused = fuse_captures(noisy_constant(20), fusion)
    single = noisy_constant(1)[0]
    assert abs(float(np.nanmean(fused)) - 0.7) < 0.0005
    assert np.nanstd(fused) < 0.6 * np.std(single)  # the spread shrinks with K


def test_mode_follows_the_majority_and_ignores_outliers():
    stack = np.full((7, 2, 2), 0.500)
    stack[:, 0, 0] = [0.500, 0.501, 0.499, 0.500, 0.450, 0.449, 0.600]  # 4 near 0.5, a pair at 0.45
    stack[:, 0, 1] = [0.300, 0.300, 0.300, 0.900, 0.9005, 0.901, 0.9015]  # bimodal: 4 at ~0.9 win
    stack[:, 1, 0] = [np.nan, 0.0, 0.4, 0.4, 0.4, np.nan, 0.4]  # invalid readings are ignored
    fused = temporal_mode(stack, bandwidth=0.002)
    assert fused[0, 0] == pytest.approx(0.500, abs=1e-6)
    assert fused[0, 1] == pytest.approx(0.90075, abs=1e-6)
    assert fused[1, 0] == pytest.approx(0.4)
    assert fused[1, 1] == pytest.approx(0.5)
    assert np.isnan(temporal_mode(np.full((3, 1, 1), np.nan))[0, 0])
    assert np.isnan(temporal_mode(stack[:, 1:, :1], min_count=5)[0, 0])  # 4 valid readings < 5


def test_mode_breaks_ties_towards_the_nearer_depth():
    stack = np.array([0.40, 0.40, 0.60, 0.60]).reshape(4, 1, 1)
    assert temporal_mode(stack)[0, 0] == pytest.approx(0.40)


def test_fuse_refuses_unknown_fusion_and_bad_stacks():
    with pytest.raises(ValueError, match="temporal"):
        fuse_captures(noisy_constant(2), "average")
    with pytest.raises(ValueError, match="depths"):
        temporal_mode(np.zeros((4, 4)))


def test_captures_round_trip_and_errors_name_the_file(tmp_path):
    stack = noisy_constant(3).astype(np.float32)
    stack[1, 0, 0] = np.nan
    save_captures(tmp_path, stack, 1000.0)
    assert [p.name for p in capture_files(tmp_path)] == ["depth_0.png", "depth_1.png", "depth_2.png"]
    loaded = load_captures(tmp_path, 3, SHAPE, 1000.0)
    assert np.isnan(loaded[1, 0, 0])
    assert np.nanmax(np.abs(loaded - stack)) <= 0.0005 + 1e-7  # 1 mm units
    with pytest.raises(FieldError, match=r"depth_3\.png: missing"):
        load_captures(tmp_path, 4, SHAPE, 1000.0)
    cv2.imwrite(str(tmp_path / "depth_1.png"), np.zeros((10, 10), np.uint16))
    with pytest.raises(FieldError, match=r"depth_1\.png: size: expected 32x24"):
        load_captures(tmp_path, 3, SHAPE, 1000.0)
    cv2.imwrite(str(tmp_path / "depth_1.png"), np.zeros((*SHAPE, 3), np.uint8))
    with pytest.raises(FieldError, match="16-bit"):
        load_captures(tmp_path, 2, SHAPE, 1000.0)
    (tmp_path / "depth_1.png").unlink()
    with pytest.raises(FieldError, match=r"depth_1\.png: missing"):
        capture_files(tmp_path)
