"""The edge-pair planner end to end: records, keys, stability, bad input and explain."""

from __future__ import annotations

import itertools
import logging
from dataclasses import replace

import numpy as np
import pytest

from core.candidates import parse_pair_key
from core.features import FEATURE_NAMES, feature_index
from core.features.clearance import ALL_FEATURE_NAMES, CLEARANCE_NAMES
from core.grasps import GripperSpec, Prefilter
from core.planners.edge_pairs import PlannerConfig, explain, features_for_keys, filtered_depth, plan
from core.scene import Scene


def test_plan_returns_a_consistent_grasp_set(cluttered_plan, cluttered: Scene, small_sample_config) -> None:
    grasps = cluttered_plan
    assert grasps.planner == "edge_pairs" and grasps.kind == "two_finger"
    assert len(grasps) == 2000 and grasps.feature_names == ALL_FEATURE_NAMES
    assert grasps.feature_names == FEATURE_NAMES + CLEARANCE_NAMES  # the 42 first, unchanged
    assert len(set(grasps.keys.tolist())) == len(grasps)
    # Removed pairs (too wide, outside the workspace, too low) never appear.
    assert set(np.unique(grasps.prefilter).tolist()) <= {Prefilter.OK, Prefilter.TOO_NARROW, Prefilter.COLLIDING,
                                                         Prefilter.APPROACH_COLLISION}
    # The width is the fitted opening of the Panda hand, at least the contacts' distance across.
    hand = small_sample_config.sweep.hand
    assert np.all(grasps.width <= hand.max_width + 1e-9)
    np.testing.assert_allclose(grasps.width, grasps.features[:, feature_index("opening", ALL_FEATURE_NAMES)] / 1000,
                               rtol=1e-6)
    across = np.abs(np.einsum("ni,ni->n", grasps.contacts_world[:, 1] - grasps.contacts_world[:, 0],
                              grasps.T_world_grasp[:, :3, 1]))
    assert np.all(grasps.width >= np.minimum(across, hand.max_width) - 1e-6)
    for key, px in zip(grasps.keys[:50], grasps.contacts_px[:50]):
        assert parse_pair_key(key) == (tuple(px[0]), tuple(px[1]))
    # Contacts are the contact pixels back-projected with the filtered depth.
    px = grasps.contacts_px.reshape(-1, 2)
    depth = filtered_depth(cluttered, small_sample_config)[px[:, 1], px[:, 0]]
    world = cluttered.pixels_to_world(px.astype(float), depth=depth)
    np.testing.assert_allclose(world.reshape(-1, 2, 3), grasps.contacts_world, atol=1e-9)
    # The TCP is the contacts' midpoint moved grasp_depth along the approach (world -z).
    depth = grasps.features[:, feature_index("grasp_depth", ALL_FEATURE_NAMES)].astype(np.float64) / 1000
    expected = grasps.contacts_world.mean(axis=1) + depth[:, None] * grasps.T_world_grasp[:, :3, 2]
    np.testing.assert_allclose(grasps.T_world_grasp[:, :3, 3], expected, atol=1e-6)
    # Fingertips above the table, contacts on the pads.
    sweep = small_sample_config.sweep
    tips = grasps.T_world_grasp[:, 2, 3] - hand.tip_offset
    assert np.all(tips >= cluttered.table_z + sweep.table_margin - 1e-6)
    local = np.einsum("nji,nkj->nki", grasps.T_world_grasp[:, :3, :3],
                      grasps.contacts_world - grasps.T_world_grasp[:, None, :3, 3])  # contacts in the TCP frames
    pad_lo, pad_hi = hand.tip_offset - hand.pad_length + sweep.pad_margin, hand.tip_offset - sweep.pad_margin
    higher = local[..., 2].min(axis=1)  # grasp z points down: the higher contact has the smaller z
    assert np.all((higher >= pad_lo - 1e-6) & (higher <= pad_hi + 1e-6))  # always on the pad
    # Both contacts on the pads whenever their height difference fits on a pad.
    fits = np.ptp(local[..., 2], axis=1) <= pad_hi - pad_lo
    assert fits.sum() > len(grasps) // 4
    assert np.all(local[fits, :, 2] <= pad_hi + 1e-6) and np.all(local[fits, :, 2] >= pad_lo - 1e-6)
    np.testing.assert_allclose(grasps.scores, grasps.quality)


def test_the_prefilter_marks_match_the_features(cluttered_plan, small_sample_config) -> None:
    grasps = cluttered_plan
    cfg = small_sample_config.candidates
    f = grasps.features.astype(np.float64)
    low = np.minimum(f[:, feature_index("height_c1")], f[:, feature_index("height_c2")]) < cfg.min_contact_height
    assert not low.any()  # removed before the sample
    narrow = f[:, feature_index("dist_3d_euclidean")] < cfg.narrow_width
    colliding = (f[:, [feature_index(n) for n in ("sphere_c1", "sphere_c2", "sphere_palm")]] > cfg.collision_points).any(1)
    approach = f[:, feature_index("sweep_points", ALL_FEATURE_NAMES)] > 0
    expected = np.select([narrow, colliding, approach],
                         [Prefilter.TOO_NARROW, Prefilter.COLLIDING, Prefilter.APPROACH_COLLISION], Prefilter.OK)
    np.testing.assert_array_equal(grasps.prefilter, expected)
    assert {Prefilter.OK, Prefilter.COLLIDING, Prefilter.APPROACH_COLLISION} <= set(grasps.prefilter.tolist())


def test_too_low_pairs_are_removed_before_the_sample(cluttered, cluttered_plan, small_sample_config) -> None:
    everything = plan(cluttered, replace(small_sample_config, candidates=replace(small_sample_config.candidates,
                                                                                 sample_size=None)))
    heights = everything.features[:, [feature_index("height_c1"), feature_index("height_c2")]]
    assert np.all(heights >= small_sample_config.candidates.min_contact_height - 1e-6)
    assert len(everything) > 2000 and len(cluttered_plan) == 2000  # the sample is full of non-low pairs
    # A low pair asked for by key is still recomputed, and marked.
    table_px = (5, 5)
    low_key = f"edge:{table_px[0]},{table_px[1]}:{table_px[0] + 20},{table_px[1]}"
    again = features_for_keys(cluttered, [low_key], small_sample_config)
    assert again.prefilter.tolist() == [Prefilter.TOO_LOW]


def test_keys_and_features_are_stable_across_seeds_and_runs(cluttered, cluttered_plan, small_sample_config) -> None:
    again = plan(cluttered, small_sample_config, seed=0)
    np.testing.assert_array_equal(again.keys, cluttered_plan.keys)
    np.testing.assert_array_equal(again.features, cluttered_plan.features)
    other = plan(cluttered, small_sample_config, seed=1)
    shared, a, b = np.intersect1d(cluttered_plan.keys, other.keys, return_indices=True)
    assert 0 < len(shared) < len(other)
    np.testing.assert_array_equal(cluttered_plan.features[a], other.features[b])
    np.testing.assert_array_equal(cluttered_plan.T_world_grasp[a], other.T_world_grasp[b])
    np.testing.assert_array_equal(cluttered_plan.prefilter[a], other.prefilter[b])


def test_sampling_all_is_a_superset(cluttered, cluttered_plan, small_sample_config) -> None:
    everything = plan(cluttered, replace(small_sample_config, candidates=replace(small_sample_config.candidates,
                                                                                 sample_size=None)))
    assert len(everything) > len(cluttered_plan)
    assert set(cluttered_plan.keys.tolist()) <= set(everything.keys.tolist())


def test_features_for_keys_recomputes_exactly_those_keys(cluttered, cluttered_plan, small_sample_config) -> None:
    picked = cluttered_plan.keys[[17, 3, 1200, 5]]
    again = features_for_keys(cluttered, picked, small_sample_config)
    np.testing.assert_array_equal(again.keys, picked)
    index = [cluttered_plan.index_of(k) for k in picked]
    np.testing.assert_array_equal(again.features, cluttered_plan.features[index])
    np.testing.assert_array_equal(again.T_world_grasp, cluttered_plan.T_world_grasp[index])
    with pytest.raises(ValueError, match="edge:9999,1:9999,2"):
        features_for_keys(cluttered, ["edge:9999,1:9999,2"], small_sample_config)
    with pytest.raises(ValueError, match="'nonsense'"):
        features_for_keys(cluttered, [picked[0], "nonsense"], small_sample_config)
    assert len(features_for_keys(cluttered, [], small_sample_config)) == 0


def test_features_for_keys_reports_removed_pairs(box_scene) -> None:
    grasps = features_for_keys(box_scene, ["edge:10,240:600,240"], PlannerConfig(depth=None))
    assert grasps.prefilter.tolist() == [Prefilter.TOO_WIDE]


def test_no_valid_depth_or_no_edges_gives_an_empty_set(box_scene, caplog) -> None:
    blank = box_scene.with_depth(np.full(box_scene.shape, np.nan, dtype=np.float32))
    flat = box_scene.with_depth(np.full(box_scene.shape, 0.6, dtype=np.float32))
    with caplog.at_level(logging.WARNING):
        for scene in (blank, flat):
            grasps = plan(scene)
            assert len(grasps) == 0 and grasps.features.shape == (0, len(ALL_FEATURE_NAMES))
    assert "no valid depth" in caplog.text and "edge points" in caplog.text


def test_impossible_config_raises_naming_the_field() -> None:
    with pytest.raises(ValueError, match="max_pair_width"):
        PlannerConfig(gripper=GripperSpec.panda(),
                      candidates=replace(PlannerConfig().candidates, max_pair_width=0.075))
    with pytest.raises(ValueError, match="kind"):
        PlannerConfig(gripper=GripperSpec(kind="suction"))


def test_progress_is_reported_monotonically(box_scene) -> None:
    calls: list[tuple[float, str]] = []
    plan(box_scene, PlannerConfig(depth=None), progress=lambda f, m: calls.append((f, m)))
    fractions = [f for f, _ in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(b >= a for a, b in itertools.pairwise(fractions))
    assert all(isinstance(m, str) and m for _, m in calls)


def test_the_box_is_grasped_across_its_top(box_scene) -> None:
    grasps = plan(box_scene, PlannerConfig(depth=None))
    best = grasps.order()[0]
    assert grasps.prefilter[best] == Prefilter.OK
    distance = grasps.features[best, feature_index("dist_3d_euclidean")]
    assert distance == pytest.approx(0.05, abs=0.003)
    assert grasps.width[best] == pytest.approx(0.080)  # nothing beside the box: the Panda's full opening
    assert grasps.contacts_world[best, :, 2] == pytest.approx([0.05, 0.05], abs=1e-3)


def test_explain_agrees_with_the_grasp_set(cluttered, cluttered_plan, small_sample_config) -> None:
    key = cluttered_plan.keys[cluttered_plan.order()[0]]
    details = explain(cluttered, cluttered_plan, key, small_sample_config)
    n = cluttered_plan.index_of(key)
    values = np.array([f["value"] for f in details["features"]])
    np.testing.assert_allclose(values, cluttered_plan.features[n].astype(np.float64))
    assert details["score"] == cluttered_plan.scores[n]
    assert details["patches"]["depth"].shape == (2, 10, 10)
    assert details["histograms"]["intensity"]["roberts"].shape == (2, 36)
    for image in ("depth", "intensity"):
        jumps = len(details["profiles"][image]["jump_indices"])
        assert jumps == values[feature_index(f"line_{image}_jumps")]
        assert len(details["profiles"][image]["values"]) == small_sample_config.features.line_samples
    for operator in ("sobel", "prewitt", "roberts"):
        peaks = details["peaks"]["depth"][operator]
        assert peaks["bins"].shape == (2, 2) and peaks["angles_deg"].shape == (2, 2)
        histogram = details["histograms"]["depth"][operator]
        assert peaks["bins"][0, 0] == int(np.argmax(histogram[0]))
    np.testing.assert_allclose(details["spheres"]["counts"], values[[feature_index("sphere_c1"),
                                                                     feature_index("sphere_palm") - 1,
                                                                     feature_index("sphere_palm")]])
    assert details["spheres"]["centres"].shape == (3, 3)
    assert {f["rating"] for f in details["features"]} <= {"green", "yellow", "red", None}
    assert details["prefilter"] in Prefilter.__members__


def test_features_beside_the_hand_fit_give_the_serial_result(cluttered: Scene, small_sample_config, monkeypatch) -> None:
    import core.planners.edge_pairs as edge_pairs

    assert small_sample_config.candidates.sample_size >= edge_pairs.PARALLEL_MIN_PAIRS  # the thread runs
    threaded = plan(cluttered, small_sample_config, seed=3)
    monkeypatch.setattr(edge_pairs, "PARALLEL_MIN_PAIRS", 10**9)
    serial = plan(cluttered, small_sample_config, seed=3)
    assert list(threaded.keys) == list(serial.keys)
    np.testing.assert_array_equal(threaded.features, serial.features)
    np.testing.assert_array_equal(threaded.T_world_grasp, serial.T_world_grasp)
    np.testing.assert_array_equal(threaded.prefilter, serial.prefilter)


def test_side_by_side_returns_both_in_order_and_raises_the_thread_error() -> None:
    from core.planners.edge_pairs import side_by_side

    assert side_by_side(lambda: "first", lambda: "second") == ("first", "second")
    assert side_by_side(lambda: 1, lambda: 2, parallel=False) == (1, 2)

    def broken() -> None:
        raise ValueError("features: wrong shape")

    with pytest.raises(ValueError, match="features: wrong shape"):
        side_by_side(broken, lambda: 2)
    ran = []
    with pytest.raises(KeyError):  # the second's error comes through too, after the thread is joined
        side_by_side(lambda: ran.append("first"), lambda: {}["missing"])
    assert ran == ["first"]
