"""The browser's Adjust view (seed 004): the records it draws, and the toggle through a real server."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest

from app.adjust_view import (
    ADJUST_VIEWS,
    VIEW_HAND,
    VIEW_SCENE,
    AdjustedRun,
    adjust_keys,
    box_edges,
    colour_set,
    path_segments,
    terms_table,
)
from app.server import GraspLabApp
from app.state import ClientState, color_options
from core.grasps import GripperSpec
from core.planners.adjust import COST_TERMS, TERM_FEATURES, box_model
from tests.app.raw_client import connect, run_async, served_app
from tests.utils import box_scene


def top_down(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [x, y, z]
    return T


def test_box_edges_are_the_twelve_edges_of_each_box():
    model = box_model(GripperSpec.panda())
    edges = box_edges(np.eye(4), names=("palm",)).astype(np.float64)
    assert edges.shape == (12, 2, 3)
    lo, hi = model.box("palm")
    lengths = np.sort(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1))
    assert np.allclose(lengths, np.sort(np.repeat(hi - lo, 4)), atol=1e-6)  # four edges along each axis
    assert np.allclose(edges.reshape(-1, 3).min(axis=0), lo, atol=1e-6)
    T = top_down(0.1, 0.2, 0.3)
    moved = box_edges(T, names=("palm",)).astype(np.float64)
    assert np.allclose(moved, edges @ T[:3, :3].T + T[:3, 3], atol=1e-6)


def test_scene_cloud_adjustment_gives_results_clouds_and_a_table():
    scene = box_scene(0.05, width=320, height=240)
    keys = ["a", "b"]
    poses = np.stack([top_down(0.012, 0.0, 0.03), top_down(0.5, 0.5, 0.03)])
    results, clouds = adjust_keys(scene, keys, poses, np.array([0.05, 0.05]), "local", VIEW_SCENE)
    assert results["a"].status == "adjusted" and results["b"].status == "no_contact"
    assert clouds["a"].shape[1] == 3 and len(clouds["a"]) > 50
    assert clouds["a"][:, 2].min() > 0.0  # the table is not part of the cloud the cost sees
    table = terms_table(results["a"], "local", VIEW_SCENE)
    for name in COST_TERMS:
        assert f"| {name.replace('_', chr(92) + '_')} |" in table
    assert "**adjusted**" in table and "**cost**" in table
    assert path_segments(results["a"]).shape == (len(results["a"].path) - 1, 2, 3)
    assert path_segments(results["b"]).shape == (1, 2, 3)  # one pose: a degenerate segment


def test_an_empty_view_is_a_reason_and_a_bad_view_is_refused():
    scene = box_scene(0.05, width=64, height=48)
    flat = scene.with_depth(np.full(scene.shape, 0.6, dtype=np.float32))  # the table only
    results, clouds = adjust_keys(flat, ["a"], top_down(0.0, 0.0, 0.03)[None], np.array([0.05]), "local", VIEW_SCENE)
    assert results["a"].status == "no_points" and "points" in results["a"].reason and clouds == {}
    with pytest.raises(ValueError, match="View"):
        adjust_keys(scene, ["a"], top_down(0.0, 0.0, 0.03)[None], np.array([0.05]), "local", "tail camera")
    assert ADJUST_VIEWS == (VIEW_SCENE, VIEW_HAND)


def test_colour_options_offer_each_term_once_a_run_exists():
    scene = box_scene(0.05, width=320, height=240)
    from core.planners.edge_pairs import plan

    grasps = plan(scene)
    state = ClientState(grasps=grasps, grasps_scene="box")
    assert not set(TERM_FEATURES) & set(color_options(state))
    key = str(grasps.keys[grasps.order()[0]])
    results, clouds = adjust_keys(scene, [key], grasps.T_world_grasp[[grasps.index_of(key)]], grasps.width[:1], "local",
                                  VIEW_SCENE)
    state.adjusted = AdjustedRun("box", "local", VIEW_SCENE, results, clouds)
    assert set(TERM_FEATURES) <= set(color_options(state))
    coloured = colour_set(grasps, state.adjusted)
    assert coloured.feature_names[-len(TERM_FEATURES):] == TERM_FEATURES
    assert np.isfinite(coloured.features[grasps.index_of(key), -len(TERM_FEATURES):]).sum() >= 9


# ---------------------------------------------------------------- through a real server


@pytest.fixture
def app(tmp_path: Path):
    with served_app(tmp_path) as app:
        yield app




def test_the_adjust_toggle_adjusts_colours_and_draws_the_selected_candidate(app: GraspLabApp) -> None:

    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack)
            await client.wait_until(lambda: session.state.grasps is not None and "Adjust" in client.components)
            n = len(client.notifications)
            await client.update("Adjust", "sideways")  # not offered: refused, state kept
            await client.wait_until(lambda: len(client.notifications) > n)
            assert session.state.adjust == "off"
            await client.update("Adjust", "local")
            await client.wait_until(lambda: session.state.adjusted is not None)
            run_ = session.state.adjusted
            assert run_.search == "local" and run_.view == VIEW_SCENE and len(run_.results) == 10
            assert set(TERM_FEATURES) <= set(color_options(session.state))
            await client.update("Colour by", "adjust_centroid_error")
            await client.wait_until(lambda: session.state.color_by == "adjust_centroid_error")
            best = int(session.state.grasps.order()[0])
            await client.update("Key", str(session.state.grasps.keys[best]))
            await client.update("Jump to key", True)
            await client.wait_until(lambda: session.state.selected == best)
            await client.wait_until(lambda: len(session.adjust._nodes) >= 4)
            names = {node.name for node in session.adjust._nodes}
            assert {"/adjust/original", "/adjust/adjusted", "/adjust/path", "/adjust/cloud"} <= names
            await client.wait_until(lambda: any("| point\\_cost |" in c for c in client.contents.values()))
            await client.update("Adjust on", VIEW_HAND)  # the near-field view, rendered in a sim worker
            await client.wait_until(lambda: session.state.adjusted is not None and session.state.adjusted.view == VIEW_HAND)
            assert len(session.state.adjusted.results) == 10
            await client.wait_until(lambda: any("hand camera" in c for c in client.contents.values()))
            await client.update("Adjust", "off")
            await client.wait_until(lambda: session.state.adjusted is None and not session.adjust._nodes)

    run_async(run)
