"""Colour mapping, filter masks and legends, without a browser."""

from __future__ import annotations

import numpy as np
import pytest

from app.colormap import GREEN, GREY, RED, YELLOW, map_values, viridis
from app.view_model import (
    FilterState,
    candidate_colors,
    count_line,
    filter_mask,
    filtered_order,
    score_rank,
)
from core.grasps import GraspSet, Prefilter


def make_grasps(n: int = 6, seed: int = 0) -> GraspSet:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = rng.uniform(-0.1, 0.1, (n, 3))
    return GraspSet(
        planner="test",
        kind="two_finger",
        keys=np.array([f"edge:{i},0:{i},9" for i in range(n)]),
        T_world_grasp=T,
        width=rng.uniform(0.02, 0.07, n),
        contacts_world=rng.uniform(-0.1, 0.1, (n, 2, 3)),
        contacts_px=rng.integers(0, 100, (n, 2, 2)),
        features=np.arange(n * 2, dtype=np.float32).reshape(n, 2),
        feature_names=("f_a", "f_b"),
        quality=rng.uniform(0, 1, n),
        scores=np.array([0.5, 2.0, -1.0, 2.0, 0.0, 1.0])[:n],
        prefilter=np.array([0, 0, 1, 3, 0, 2], dtype=np.int8)[:n],
    )


def test_viridis_endpoints_and_monotone_luminance() -> None:
    colors = viridis(np.linspace(0, 1, 50)).astype(float)
    assert tuple(colors[0]) == (68, 1, 84) and tuple(colors[-1]) == (253, 231, 37)
    luminance = colors @ np.array([0.2126, 0.7152, 0.0722])
    assert np.all(np.diff(luminance) > 0), "viridis must brighten monotonically"


def test_map_values_normalises_to_range() -> None:
    colors, lo, hi = map_values([2.0, 4.0, np.nan, 3.0])
    assert (lo, hi) == (2.0, 4.0)
    np.testing.assert_array_equal(colors[0], viridis([0.0])[0])
    np.testing.assert_array_equal(colors[1], viridis([1.0])[0])
    np.testing.assert_array_equal(colors[2], GREY)
    np.testing.assert_array_equal(colors[3], viridis([0.5])[0])


def test_label_colours() -> None:
    grasps = make_grasps()
    labels = np.array([0, 1, 2, -1, -1, 2])
    colors, legend = candidate_colors(grasps, labels, "label")
    assert [tuple(c) for c in colors] == [RED, YELLOW, GREEN, GREY, GREY, GREEN]
    assert legend.kind == "categorical"


def test_feature_colour_legend_has_range_and_unit() -> None:
    grasps = make_grasps()
    colors, legend = candidate_colors(grasps, np.full(6, -1), "f_b", units={"f_b": "mm"})
    assert (legend.lo, legend.hi, legend.unit) == (1.0, 11.0, "mm")
    np.testing.assert_array_equal(colors[0], viridis([0.0])[0])
    with pytest.raises(ValueError, match="unknown feature"):
        candidate_colors(grasps, np.full(6, -1), "nope")


def test_filters_combine_as_mask() -> None:
    grasps = make_grasps()
    labels = np.array([0, -1, -1, 2, -1, -1])
    assert filter_mask(grasps, labels, FilterState()).all()
    hide = filter_mask(grasps, labels, FilterState(hide_prefiltered=True))
    np.testing.assert_array_equal(hide, grasps.prefilter == Prefilter.OK)
    unlabeled = filter_mask(grasps, labels, FilterState(labels="unlabeled"))
    np.testing.assert_array_equal(unlabeled, labels == -1)
    ranged = filter_mask(grasps, labels, FilterState(range_feature="f_a", range_lo=2.0, range_hi=6.0))
    np.testing.assert_array_equal(ranged, [False, True, True, True, False, False])
    both = filter_mask(grasps, labels, FilterState(range_feature="f_a", range_lo=2.0, range_hi=6.0, labels="unlabeled"))
    np.testing.assert_array_equal(both, ranged & unlabeled)


def test_top_n_brute_force() -> None:
    grasps = make_grasps()
    labels = np.full(6, -1)
    for n in range(1, 7):
        mask = filter_mask(grasps, labels, FilterState(top_n=n, hide_prefiltered=True))
        ok = np.flatnonzero(grasps.prefilter == 0)
        best = sorted(ok, key=lambda i: (-grasps.scores[i], grasps.keys[i]))[:n]
        np.testing.assert_array_equal(np.flatnonzero(mask), sorted(best))


def test_score_rank_and_filtered_order() -> None:
    grasps = make_grasps()
    rank = score_rank(grasps)
    # scores 0.5, 2.0, -1.0, 2.0, 0.0, 1.0 and prefilter 0, 0, 1, 3, 0, 2: the unmarked
    # 1, 0, 4 come first by score, then the marked 3, 5, 2 (a marked candidate never ranks
    # above an unmarked one, whatever its score).
    np.testing.assert_array_equal(rank, [1, 0, 5, 3, 2, 4])
    mask = np.array([True, False, True, True, False, True])
    np.testing.assert_array_equal(filtered_order(grasps, mask), [0, 3, 5, 2])


def test_filter_state_round_trip() -> None:
    state = FilterState(top_n=5, range_feature="f_a", range_lo=1.0, labels="labeled", hide_prefiltered=True)
    again = FilterState.from_dict(state.to_dict())
    assert again.to_dict() == state.to_dict()
    assert count_line(812, 10000) == "showing 812 of 10,000"
