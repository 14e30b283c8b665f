"""The centre-point overlay (seed 003 §3.3): the centre, A, B, C, their plane and its normal on a
selected candidate, computed from the candidate and drawn through a real server."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.centre_point_view import NORMAL_LENGTH, centre_point_parts
from app.config import PlannerDefaults, ServeConfig
from app.scene_view import ViewStyle
from app.server import GraspLabApp
from core.grasps import GraspSet, Prefilter
from core.planners.centre_point import (
    FEATURE_NAMES,
    STATUSES,
    CentrePointConfig,
    centre_grasp,
    plan_centre_points,
)
from tests.app.browser import free_port
from tests.app.raw_client import connect, run_async
from tests.utils import box_scene


def tilted_plate(tilt_deg: float) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(-0.04, 0.0401, 0.002), np.arange(-0.02, 0.0201, 0.002))
    flat = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)]
    return flat @ Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix().T + [0.5, 0.0, 0.05]


def one_candidate(tilt_deg: float) -> GraspSet:
    grasp = centre_grasp(tilted_plate(tilt_deg), 0.0, CentrePointConfig())
    features = np.array([[grasp.tilt_deg, grasp.width, grasp.height, grasp.n_points, grasp.region_min,
                          STATUSES.index(grasp.status)]], dtype=np.float32)
    ok = grasp.status == "ok"
    return GraspSet(
        planner="centre_point", kind="two_finger", keys=np.array(["centre:10,20"]), T_world_grasp=grasp.T_world_grasp[None],
        width=np.array([grasp.width]), contacts_world=np.vstack([grasp.centre, grasp.region_points])[None],
        contacts_px=np.zeros((1, 4, 2)), features=features, feature_names=FEATURE_NAMES, quality=np.ones(1),
        scores=np.ones(1), prefilter=np.array([Prefilter.OK if ok else Prefilter.NOT_GRASPABLE], dtype=np.int8),
    )


def test_the_plane_passes_through_the_three_points_and_the_normal_is_its_normal():
    parts = centre_point_parts(one_candidate(20.0), 0)
    assert parts is not None and parts.status == "ok"
    expected = Rotation.from_euler("x", 20.0, degrees=True).as_matrix() @ [0.0, 0.0, 1.0]
    assert np.allclose(parts.normal, expected, atol=1e-6)
    A, B, C = parts.region_points
    assert abs(parts.normal @ (B - A)) < 1e-9 and abs(parts.normal @ (C - A)) < 1e-9  # Formula 2: n ⊥ AB, n ⊥ AC
    assert np.allclose((parts.plane - parts.centre) @ parts.normal, 0.0, atol=1e-9)  # the patch lies in the plane
    reach = np.linalg.norm(parts.region_points - parts.centre, axis=1).max()
    assert np.all(np.abs((parts.plane - parts.centre) @ np.eye(3)).max(axis=1) > 0)
    assert np.linalg.norm(parts.plane[0] - parts.centre) > reach  # the patch covers A, B and C
    start, end = parts.normal_segment[0]
    assert np.allclose(start, parts.centre) and np.allclose(end - start, NORMAL_LENGTH * expected)


def test_a_standing_plate_says_why_and_other_planners_draw_nothing():
    parts = centre_point_parts(one_candidate(75.0), 0)
    assert parts is not None and parts.status == "standing" and "standing" in parts.meaning
    edge = one_candidate(20.0)
    from dataclasses import replace

    assert centre_point_parts(replace(edge, planner="edge_pairs", keys=np.array(["edge:1,2:3,4"])), 0) is None


@pytest.fixture
def app(tmp_path: Path):
    config = ServeConfig(
        scene="single_000", port=free_port(), db=tmp_path / "labels.sqlite", style=ViewStyle(max_points=3000),
        planner=PlannerDefaults(sample_size=200),
    )
    app = GraspLabApp(config)
    try:
        yield app
    finally:
        app.close()


def test_selecting_a_centre_point_candidate_draws_its_plane(app: GraspLabApp) -> None:
    grasps, _ = plan_centre_points(box_scene(0.05, width=320, height=240))
    assert len(grasps) == 1

    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack)
            await client.wait_until(lambda: session.state.grasps is not None)
            # The browser's Planner panel does not offer centre_point yet (issue 14), so the overlay
            # is driven as Session._select drives it, through the session's queue.
            session._later(lambda: session.centre_point.show(centre_point_parts(grasps, 0)))
            await client.wait_until(lambda: len(session.centre_point._nodes) == 4)
            names = {node.name for node in session.centre_point._nodes}
            assert names == {"/centre_point/centre", "/centre_point/normal", "/centre_point/plane", "/centre_point/abc"}
            await client.wait_until(lambda: any("plane tilt" in c for c in client.contents.values()))
            session._later(lambda: session.centre_point.show(None))
            await client.wait_until(lambda: not session.centre_point._nodes)

    run_async(run)


def test_the_planner_panel_plans_centre_points_and_a_selection_draws_them(app: GraspLabApp) -> None:

    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack)
            await client.wait_until(lambda: session.state.grasps is not None and "Planner" in client.components)
            await client.update("Planner", "centre_point")
            await client.wait_until(lambda: session.state.grasps is not None and session.state.grasps.planner == "centre_point")
            key = str(session.state.grasps.keys[session.state.grasps.order()[0]])
            await client.update("Key", key)
            await client.update("Jump to key", True)
            await client.wait_until(lambda: len(session.centre_point._nodes) >= 3)
            assert "/centre_point/plane" in {node.name for node in session.centre_point._nodes}

    run_async(run)
