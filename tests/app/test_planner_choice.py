"""The browser's planner choice (issue 14) through the real Services: GPA planners on shipped scenes."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import ServeConfig
from app.planner_choice import PLANNER_OPTIONS, drawable, picking_order_markdown
from app.services import Services
from core.grasps import GraspSet
from core.planners.gpa import METRIC_NAMES, candidate_kinds


@pytest.fixture(scope="module")
def services(tmp_path_factory):
    services = Services(ServeConfig(scene="packed_001", db=tmp_path_factory.mktemp("db") / "labels.sqlite"))
    yield services
    services.close()


def test_gpa_plans_in_the_browser_with_its_metrics_order_and_inspector(services) -> None:
    grasps = services.plan("packed_001", 1000, 0, planner="gpa")
    assert grasps.planner == "gpa" and len(grasps) > 0
    assert tuple(grasps.feature_names) == METRIC_NAMES
    assert np.all(np.isfinite(grasps.contacts_world))  # drawable and storable
    assert all(services.units[name] for name in METRIC_NAMES)  # colour-by legend units
    ranked = services.rank(grasps, "heuristic")
    np.testing.assert_array_equal(ranked.scores, grasps.scores)  # GPA keeps its own scores
    order = services.picking_order("packed_001", "gpa")
    lines = [line for line in order.splitlines() if line[:1].isdigit()]
    assert lines and lines[0].startswith("1. object ")
    assert "three_finger" in order or "suction" in order
    best = str(grasps.keys[int(np.argmax(grasps.scores))])
    explanation = services.explain("packed_001", grasps, best)
    rows = {row.name: row for row in explanation.features}
    assert rows["d_cog"].unit == "m" and rows["d_cog"].rating in ("green", "yellow", "red")
    assert ":" in rows["mode"].meaning  # "<mode>: <why>"
    services.ensure_registered("packed_001", grasps)  # the label store takes GPA candidates
    assert services.plan("packed_001", 1000, 0, planner="gpa") is grasps  # cached


@pytest.mark.parametrize("planner", [p for p in PLANNER_OPTIONS if p not in ("edge_pairs", "gpa")])
def test_each_single_mode_planner_runs_on_a_shipped_scene(services, planner: str) -> None:
    grasps = services.plan("packed_001", 1000, 0, planner=planner)
    assert grasps.planner == planner
    assert len(grasps) == 0 or set(candidate_kinds(grasps)) <= {"suction", "three_finger", "two_finger"}


def test_unknown_planner_is_refused_and_edge_pairs_has_no_picking_order(services) -> None:
    with pytest.raises(ValueError, match="Planner"):
        services.plan("packed_001", 1000, 0, planner="nope")
    assert "edge pairs" in picking_order_markdown((), "edge_pairs")


def test_drawable_repeats_the_last_contact_in_empty_slots() -> None:
    nan = np.nan
    contacts = np.array([[[1, 2, 3], [nan, nan, nan], [nan, nan, nan]], [[0, 0, 0], [1, 1, 1], [nan, nan, nan]]])
    grasps = GraspSet(
        planner="gpa", kind="suction", keys=np.array(["sc:1:0,0,0", "bbox:1:0,0,0:0"]),
        T_world_grasp=np.stack([np.eye(4)] * 2), width=np.array([0.02, 0.05]), contacts_world=contacts,
        contacts_px=np.full((2, 3, 2), nan), features=np.zeros((2, 0), np.float32), feature_names=(),
        quality=np.zeros(2), scores=np.zeros(2), prefilter=np.zeros(2, np.int8),
    )
    out = drawable(grasps).contacts_world
    np.testing.assert_array_equal(out[0], [[1, 2, 3]] * 3)
    np.testing.assert_array_equal(out[1], [[0, 0, 0], [1, 1, 1], [1, 1, 1]])


def test_the_cup_runs_in_sim_from_the_browser_services(services) -> None:
    from sim.hands import SUCTION_ROBOT_URDF

    # packed_000: SC finds cups there (none on packed_001 since its flatness filter measures the seal)
    grasps = services.plan("packed_000", 1000, 0, planner="suction")
    best = int(np.argmax(np.where(grasps.prefilter == 0, grasps.scores, -np.inf)))
    outcome = services.simulate("packed_000", grasps.T_world_grasp[best], float(grasps.width[best]), "floating",
                                "suction")
    assert outcome.trace is not None and outcome.trace.robot_urdf == SUCTION_ROBOT_URDF
    assert outcome.reason in ("success", "empty", "slipped", "collision", "wrong_object"), outcome.reason
    from sim.hands import ARM_SUCTION_ROBOT_URDF

    on_arm = services.simulate("packed_000", grasps.T_world_grasp[best], 0.02, "arm", "suction")
    assert on_arm.mode == "arm" and on_arm.trace is not None and on_arm.trace.robot_urdf == ARM_SUCTION_ROBOT_URDF


def test_the_planner_panel_plans_gpa_and_shows_the_picking_order(tmp_path) -> None:
    """A real server and a bare websocket client: the Planner dropdown, the order, colour-by a GPA metric."""
    import contextlib

    from app.config import PlannerDefaults
    from app.scene_view import ViewStyle
    from app.server import GraspLabApp
    from tests.app.browser import free_port
    from tests.app.raw_client import connect, run_async

    config = ServeConfig(scene="packed_001", port=free_port(), db=tmp_path / "labels.sqlite",
                         style=ViewStyle(max_points=3000), planner=PlannerDefaults(sample_size=100))
    app = GraspLabApp(config)


    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack)
            await client.wait_until(lambda: session.state.grasps is not None and "Planner" in client.components)
            await client.update("Planner", "gpa")
            await client.wait_until(lambda: session.state.grasps.planner == "gpa")
            await client.wait_until(lambda: any(c.startswith("**Picking order**") for c in client.contents.values()))
            order = next(c for c in client.contents.values() if c.startswith("**Picking order**"))
            assert "1. object " in order and "→" in order
            await client.update("Colour by", "d_cog")
            await client.wait_until(lambda: session.state.color_by == "d_cog")
            n = len(client.notifications)
            await client.update("Planner", "nope")  # not offered: refused, state kept
            await client.wait_until(lambda: len(client.notifications) > n)
            assert session.state.planner == "gpa"

    try:
        run_async(run)
    finally:
        app.close()


def test_the_project_hands_replay_from_their_traces() -> None:
    from app.replay import robot_configuration, robot_urdf
    from core.planners import get_planner
    from sim.bullet import stdout_to_stderr
    from sim.execute_kinds import simulate_candidate
    from sim.hands import SUCTION_ROBOT_URDF, THREE_FINGER_ROBOT_URDF
    from sim.scenegen import SceneGenConfig, generate_scene

    cup, hand = robot_urdf(SUCTION_ROBOT_URDF), robot_urdf(THREE_FINGER_ROBOT_URDF)
    assert len(cup.actuated_joint_names) == 0
    assert hand.actuated_joint_names == [f"finger{i}_{p}_joint" for i in range(3) for p in ("proximal", "distal")]
    with stdout_to_stderr():
        scene = generate_scene(SceneGenConfig(kind="single"), seed=0, index=0)
        cup_point = get_planner("suction").plan(scene).T_world_grasp[0]  # a top-down frame over the object
        T = np.diag([1.0, -1.0, -1.0, 1.0])
        T[:3, 3] = cup_point[:3, 3] - [0.0, 0.0, 0.02]
        outcome = simulate_candidate(scene, "three_finger", T, 0.07)  # held or not, the trace is recorded
    trace = outcome.trace
    assert trace.robot_urdf == THREE_FINGER_ROBOT_URDF
    last = trace.n_frames - 1
    np.testing.assert_array_equal(robot_configuration(trace, last, 6), np.tile(trace.fingers[last], 3))
