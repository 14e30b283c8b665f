"""The planner registry: lookup by name and key prefix, refusals, the edge-pair adapter."""

from __future__ import annotations

import numpy as np
import pytest

from core.planners import (
    DEFAULT_PLANNER,
    Planner,
    get_planner,
    key_planner,
    planner_entries,
    planner_for_key,
    register_planner,
)
from tests.core.synthetic import box_on_table


def test_edge_pairs_is_registered_and_is_a_planner():
    names = [entry.name for entry in planner_entries()]
    assert DEFAULT_PLANNER in names
    planner = get_planner(DEFAULT_PLANNER)
    assert isinstance(planner, Planner)
    assert planner.kind == "two_finger"


def test_unknown_planner_names_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown; expected one of .*edge_pairs"):
        get_planner("no_such_planner")


def test_key_prefix_lookup():
    assert key_planner("edge:1,2:3,4") == "edge"
    assert planner_for_key("edge:1,2:3,4").name == "edge_pairs"
    for bad in ("edge", ":1,2", "edge:"):
        with pytest.raises(ValueError, match="expected '<planner>:<geometry>'"):
            key_planner(bad)
    with pytest.raises(ValueError, match="no registered planner makes 'zzz:' keys"):
        planner_for_key("zzz:1")


def test_names_with_separator_or_duplicates_are_refused():
    with pytest.raises(ValueError, match="without ':'"):
        register_planner("a:b", lambda: None, "x", "two_finger")
    with pytest.raises(ValueError, match="already registered"):
        register_planner(DEFAULT_PLANNER, lambda: None, "x", "two_finger")


def test_keys_round_trip_through_the_planner():
    """Re-planning a plan's keys gives back the same rows (labels keep pointing at the same grasp)."""
    scene = box_on_table()
    planner = get_planner(DEFAULT_PLANNER)
    grasps = planner.plan(scene, seed=3)
    assert len(grasps) > 5
    keys = list(grasps.keys[::-1][:5])
    again = planner.features_for_keys(scene, keys)
    np.testing.assert_array_equal(again.keys, np.array(keys))
    rows = [grasps.index_of(k) for k in keys]
    np.testing.assert_allclose(again.features, grasps.features[rows])
    np.testing.assert_allclose(again.T_world_grasp, grasps.T_world_grasp[rows])
