"""Edge points, pairs, keys, the prefilter rules, sampling and top-down poses."""

from __future__ import annotations

import numpy as np
import pytest

from core.candidates import (
    CandidateConfig,
    canonical_order,
    detect_edge_points,
    indexed_pair_keys,
    pair_chunks,
    pair_count,
    pair_keys,
    parse_pair_key,
    prefilter_codes,
    removal_codes,
    sample_indices,
    top_down_poses,
)
from core.grasps import Prefilter
from tests.core.synthetic import box_on_table

CONFIG = CandidateConfig()
ROBOT = np.zeros(3)


@pytest.fixture(scope="module")
def box_scene():
    return box_on_table(0.05)


def test_edge_points_outline_the_box_on_its_near_side(box_scene) -> None:
    edges = detect_edge_points(box_scene.depth, box_scene.rgb, CONFIG)
    assert edges.dtype == np.int64 and edges.shape[1] == 2
    # Sorted lexicographically by (u, v) and unique.
    keys = edges[:, 0] * 10_000 + edges[:, 1]
    assert np.all(np.diff(keys) > 0)
    # All on the cube's top face (snapped to the near side), forming its outline.
    assert np.all(box_scene.segmentation[edges[:, 1], edges[:, 0]] == 1)
    assert edges[:, 0].min() == 293 and edges[:, 0].max() == 347
    assert 180 <= len(edges) <= 230  # about 4 x 54 px


def test_without_snapping_canny_puts_half_the_outline_on_the_table(box_scene) -> None:
    edges = detect_edge_points(box_scene.depth, None, CandidateConfig(snap_to_near_side=False))
    labels = box_scene.segmentation[edges[:, 1], edges[:, 0]]
    assert 0.25 < np.mean(labels == 0) < 0.75


def test_no_edge_points_on_a_flat_table_or_invalid_depth(box_scene) -> None:
    flat = np.full((120, 160), 0.6, dtype=np.float32)
    assert detect_edge_points(flat).shape == (0, 2)
    assert detect_edge_points(np.full((120, 160), np.nan)).shape == (0, 2)


def test_intensity_edges_add_points_where_depth_is_flat(box_scene) -> None:
    rgb = box_scene.rgb.copy()
    rgb[100:140, 100:140] = (20, 20, 20)  # a dark print on the flat table
    depth_only = detect_edge_points(box_scene.depth, rgb, CONFIG)
    both = detect_edge_points(box_scene.depth, rgb, CandidateConfig(intensity_edges=True))
    assert len(both) > len(depth_only) + 100
    with pytest.raises(ValueError, match="intensity_edges"):
        detect_edge_points(box_scene.depth, None, CandidateConfig(intensity_edges=True))


@pytest.mark.parametrize(("n", "chunk"), [(0, 5), (1, 5), (2, 1), (7, 3), (30, 50), (31, 7)])
def test_pair_chunks_enumerate_every_pair_once(n: int, chunk: int) -> None:
    parts = list(pair_chunks(n, chunk))
    i = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, int)
    j = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0, int)
    expected_i, expected_j = np.triu_indices(n, 1)
    np.testing.assert_array_equal(i, expected_i)
    np.testing.assert_array_equal(j, expected_j)
    assert len(i) == pair_count(n)


def test_keys_are_canonical_and_parse_back() -> None:
    a, b = canonical_order(np.array([[355, 120], [5, 9], [5, 2]]), np.array([[312, 118], [5, 3], [6, 0]]))
    keys = pair_keys(a, b)
    assert keys.tolist() == ["edge:312,118:355,120", "edge:5,3:5,9", "edge:5,2:6,0"]
    assert parse_pair_key(keys[0]) == ((312, 118), (355, 120))
    px = np.array([[5, 2], [5, 3], [6, 0], [312, 118], [355, 120]])
    i, j = np.array([3, 1, 0]), np.array([4, 4, 2])
    np.testing.assert_array_equal(indexed_pair_keys(px, i, j), pair_keys(px[i], px[j]))


@pytest.mark.parametrize("key", ["edge:1,2:1,2", "edge:5,5:4,9", "edge:1,2", "pair:1,2:3,4", "edge:-1,2:3,4", ""])
def test_bad_keys_raise_naming_the_key(key: str) -> None:
    with pytest.raises(ValueError, match=f"key {key!r}".replace("(", r"\(")):
        parse_pair_key(key)


def _codes(width, heights=(0.05, 0.05), spheres=(0, 0, 0), centre=(0.3, 0.0, 0.05), approach=False) -> int:
    return int(
        prefilter_codes(
            np.array([width]), np.array([heights]), np.array([spheres], dtype=float), np.array([centre]), ROBOT, CONFIG,
            approach_collision=np.array([approach]),
        )[0]
    )


def test_each_prefilter_rule_on_hand_made_pairs() -> None:
    assert _codes(0.050) == Prefilter.OK
    assert _codes(0.014) == Prefilter.TOO_NARROW  # < 15 mm
    assert _codes(0.016) == Prefilter.OK
    assert _codes(0.101) == Prefilter.TOO_WIDE  # > 100 mm: removed
    assert _codes(0.050, heights=(0.05, 0.010)) == Prefilter.TOO_LOW  # a contact < 15 mm up
    assert _codes(0.050, spheres=(0, 31, 0)) == Prefilter.COLLIDING  # > 30 points
    assert _codes(0.050, spheres=(30, 30, 30)) == Prefilter.OK
    assert _codes(0.050, centre=(0.9, 0.0, 0.05)) == Prefilter.OUTSIDE_WORKSPACE  # > 0.855 m
    assert _codes(0.050, approach=True) == Prefilter.APPROACH_COLLISION  # the swept hand meets points
    # Removal rules (now with too low, issue 11) take precedence, then narrow, colliding, approach.
    assert _codes(0.010, heights=(0.0, 0.0), spheres=(99, 99, 99)) == Prefilter.TOO_LOW
    assert _codes(0.010, spheres=(99, 99, 99), approach=True) == Prefilter.TOO_NARROW
    assert _codes(0.050, spheres=(99, 99, 99), approach=True) == Prefilter.COLLIDING
    assert _codes(0.050, heights=(0.0, 0.0), spheres=(99, 99, 99)) == Prefilter.TOO_LOW
    assert _codes(0.2, centre=(2.0, 0, 0)) == Prefilter.OUTSIDE_WORKSPACE


def test_removal_codes_and_unlimited_workspace() -> None:
    width = np.array([0.05, 0.2, 0.05, np.nan])
    centres = np.array([[0.1, 0, 0], [0.1, 0, 0], [5.0, 0, 0], [0.1, 0, 0]])
    assert removal_codes(width, centres, ROBOT, CONFIG).tolist() == [0, 5, 4, 5]
    unlimited = CandidateConfig(workspace_radius=None)
    assert removal_codes(width, centres, ROBOT, unlimited).tolist() == [0, 5, 0, 5]
    heights = np.array([[0.05, 0.014], [0.0, 0.0], [0.0, 0.0], [0.05, 0.05]])
    assert removal_codes(width, centres, ROBOT, CONFIG, heights).tolist() == [2, 5, 4, 5]


def test_sampling_is_seeded_sorted_and_complete_when_asked() -> None:
    a = sample_indices(1000, 100, seed=3)
    assert a.tolist() == sample_indices(1000, 100, seed=3).tolist()
    assert a.tolist() != sample_indices(1000, 100, seed=4).tolist()
    assert len(np.unique(a)) == 100 and np.all(np.diff(a) > 0)
    assert sample_indices(50, None).tolist() == list(range(50))
    assert sample_indices(50, 80).tolist() == list(range(50))


def test_top_down_poses_follow_formats_md() -> None:
    rng = np.random.default_rng(2)
    xyz1 = rng.normal(size=(50, 3))
    xyz2 = xyz1 + rng.normal(size=(50, 3)) * 0.05
    xyz2[0] = xyz1[0] + [0.0, 0.0, 0.03]  # vertically aligned: no horizontal direction
    T = top_down_poses(xyz1, xyz2)
    R = T[:, :3, :3]
    np.testing.assert_allclose(R.transpose(0, 2, 1) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R[:, :, 2], np.broadcast_to([0, 0, -1.0], (50, 3)))
    np.testing.assert_allclose(T[:, :3, 3], (xyz1 + xyz2) / 2)
    horizontal = (xyz2 - xyz1)[1:, :2]
    horizontal /= np.linalg.norm(horizontal, axis=1, keepdims=True)
    np.testing.assert_allclose(R[1:, :2, 1], horizontal, atol=1e-12)
    np.testing.assert_allclose(R[0, :, 1], [1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"depth_edge_low": 0.02, "depth_edge_high": 0.01}, "depth_edge_low"),
        ({"narrow_width": 0.2}, "narrow_width"),
        ({"sample_size": 0}, "sample_size"),
        ({"workspace_radius": -1.0}, "workspace_radius"),
        ({"collision_points": -1}, "collision_points"),
        ({"chunk_size": 0}, "chunk_size"),
    ],
)
def test_candidate_config_rejects_impossible_values(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        CandidateConfig(**kwargs)
