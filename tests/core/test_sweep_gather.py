"""The KD-tree gather of core.sweep against a brute-force per-candidate neighbour list."""

from __future__ import annotations

import numpy as np
import pytest

from core.sweep import CloudIndex, gather, to_grasp_frames, world_bounds
from tests.core.test_sweep import random_poses


def _brute_force(index: CloudIndex, T: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> set[tuple[int, int]]:
    """Every (candidate, point) with the point inside any of the candidate's boxes, one candidate at a time."""
    found = set()
    every = np.arange(len(index))
    for n in range(T.shape[0]):
        xyz = to_grasp_frames(index, T, np.full(len(index), n), every)
        inside = np.zeros(len(index), dtype=bool)
        for b in range(lo.shape[1]):
            inside |= np.all((xyz >= lo[n, b][:, None]) & (xyz <= hi[n, b][:, None]), axis=0)
        found.update((n, int(m)) for m in np.flatnonzero(inside))
    return found


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("top_down", [True, False])
@pytest.mark.parametrize("cell", [0.25, 0.02])  # one cell per box, and boxes cut into several cells
def test_gather_finds_each_point_inside_a_candidates_boxes_exactly_once(seed: int, top_down: bool, cell: float) -> None:
    rng = np.random.default_rng(seed)
    n = 30
    T = random_poses(rng, n, top_down, spread=0.06)
    near = T[rng.integers(0, n, 300), :3, 3] + rng.normal(scale=0.03, size=(300, 3))
    points = np.concatenate([rng.uniform(-0.12, 0.12, (300, 3)), near])
    index = CloudIndex(points)
    # Two overlapping boxes of random sizes per candidate (a point in both is owned by box 0),
    # and one empty box (hi < lo) in a few candidates.
    lo = rng.uniform(-0.05, 0.0, (n, 2, 3))
    hi = lo + rng.uniform(0.005, 0.06, (n, 2, 3))
    hi[:3, 1, 0] = lo[:3, 1, 0] - 0.01
    got = gather(index, T, lo, hi, cell)

    owned = list(zip(got.cand.tolist(), got.point.tolist()))
    expected = _brute_force(index, T, lo, hi)
    assert len(owned) == len(set(owned)), "a point is gathered twice for one candidate"
    assert set(owned) == expected
    assert len(expected) > 100
    # The gathered grasp-frame points are the cloud's, transformed exactly as to_grasp_frames does.
    np.testing.assert_array_equal(got.xyz, to_grasp_frames(index, T, got.cand, got.point))
    local = np.einsum("kji,kj->ik", T[got.cand, :3, :3], points[got.point] - T[got.cand, :3, 3])
    np.testing.assert_allclose(got.xyz, local, atol=1e-12)


def test_gather_of_an_empty_cloud_or_no_candidates_is_empty() -> None:
    T = np.eye(4)[None]
    lo, hi = np.full((1, 1, 3), -0.01), np.full((1, 1, 3), 0.01)
    assert len(gather(CloudIndex(np.zeros((0, 3))), T, lo, hi, 0.25)) == 0
    assert len(gather(CloudIndex(np.zeros((5, 3))), T[:0], lo[:0], hi[:0], 0.25)) == 0
    assert len(gather(CloudIndex(np.zeros((5, 3))), T, lo, hi, 0.25)) == 5


@pytest.mark.parametrize("seed", range(3))
def test_gather_on_a_cloud_cut_beforehand_finds_the_same_points(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 30
    T = random_poses(rng, n, True, spread=0.06)
    points = rng.uniform(-0.2, 0.2, (2000, 3))
    lo = rng.uniform(-0.04, 0.0, (n, 2, 3))
    hi = lo + rng.uniform(0.005, 0.05, (n, 2, 3))
    index = CloudIndex(points)
    narrowed = gather(index, T, lo, hi, 0.25)
    cut, kept = index.within(*world_bounds(T, lo, hi))
    assert kept is not None and len(cut) < len(index)  # the cut drops points
    shared = gather(cut, T, lo, hi, 0.25, narrow=False)  # indices into the cut cloud
    assert sorted(zip(shared.cand.tolist(), kept[shared.point].tolist())) == sorted(
        zip(narrowed.cand.tolist(), narrowed.point.tolist())
    )
