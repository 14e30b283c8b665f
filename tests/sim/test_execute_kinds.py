"""The project's suction cup and three-finger hand in pybullet: they load, hold, and break."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.bullet import connect_direct
from sim.execute_kinds import SuctionSimConfig, execute_candidate, execute_suction
from sim.hands import SUCTION_ROBOT_URDF, SUCTION_URDF, THREE_FINGER_URDF, resolve_robot_urdf
from tests.sim.conftest import BOX, TOP_DOWN, top_down_grasp


def test_the_project_urdfs_load_in_pybullet() -> None:
    client = connect_direct()
    try:
        cup = client.loadURDF(str(SUCTION_URDF))
        hand = client.loadURDF(str(THREE_FINGER_URDF))
        assert client.getNumJoints(cup) == 0
        names = [client.getJointInfo(hand, j)[1].decode() for j in range(client.getNumJoints(hand))]
        assert names == [f"finger{i}_{part}_joint" for i in range(3) for part in ("proximal", "distal")]
        # three fingers 120 degrees apart around the palm axis
        bases = np.array([client.getJointInfo(hand, j)[14] for j in range(0, 6, 2)])
        angles = np.sort(np.degrees(np.arctan2(bases[:, 1], bases[:, 0])) % 360)
        np.testing.assert_allclose(np.diff(angles), 120.0, atol=1e-3)
        lo, hi = client.getAABB(cup)
        assert 0.085 <= hi[2] - lo[2] <= 0.085 + 0.008  # flange face to the cup lip (+ pybullet's AABB margin)
    finally:
        client.disconnect()
    assert resolve_robot_urdf(SUCTION_ROBOT_URDF) == SUCTION_URDF
    with pytest.raises(ValueError, match="robot_urdf"):
        resolve_robot_urdf("pybullet_data:franka_panda/panda.urdf")


def test_suction_on_the_top_face_centre_holds(box_world) -> None:
    outcome = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, record=True)
    assert outcome.success and outcome.reason == "success", outcome.detail
    assert outcome.lifted_object == 1 and outcome.rise >= 0.10
    trace = outcome.trace
    assert trace.robot_urdf == SUCTION_ROBOT_URDF and trace.n_frames > 10
    assert trace.outcome["reason"] == "success"
    assert trace.object_poses[-1, 0, 2, 3] - trace.object_poses[0, 0, 2, 3] > 0.1


def test_the_seal_breaks_when_the_cup_overhangs_the_face(box_world) -> None:
    outcome = execute_candidate(box_world, "suction", top_down_grasp(0.02, 0.0, BOX), 0.02)
    assert outcome.reason == "empty" and "no seal" in outcome.detail and "disc" in outcome.detail


def test_the_seal_breaks_when_the_approach_is_tilted_off_the_normal(box_world) -> None:
    tilted = top_down_grasp(0.0, 0.0, BOX)
    tilted[:3, :3] = Rotation.from_euler("x", 35, degrees=True).as_matrix() @ TOP_DOWN
    outcome = execute_candidate(box_world, "suction", tilted, 0.02)
    assert outcome.reason == "empty" and "off the face normal" in outcome.detail


def test_a_load_above_the_vacuum_limit_breaks_the_seal_in_the_lift(box_world) -> None:
    weak = SuctionSimConfig(vacuum_pressure=2000.0)  # 0.63 N: less than the cube's weight
    outcome = execute_suction(box_world, top_down_grasp(0.0, 0.0, BOX), suction=weak)
    assert outcome.reason == "slipped" and "seal broke" in outcome.detail
    strong = execute_suction(box_world, top_down_grasp(0.0, 0.0, BOX), suction=SuctionSimConfig())
    assert strong.success


def test_three_fingers_hold_the_cube_and_close_on_nothing_beside_it(box_world) -> None:
    outcome = execute_candidate(box_world, "three_finger", top_down_grasp(0.0, 0.0, 0.03), 0.06, record=True)
    assert outcome.success, outcome.detail
    assert outcome.trace.fingers.shape[1] == 2 and outcome.trace.fingers[-1, 0] > outcome.trace.fingers[0, 0]
    beside = execute_candidate(box_world, "three_finger", top_down_grasp(0.2, 0.0, 0.03), 0.06)
    assert beside.reason == "empty"


def test_two_fingers_go_to_the_panda_and_arm_mode_is_refused_for_the_new_hands(box_world) -> None:
    outcome = execute_candidate(box_world, "two_finger", top_down_grasp(0.0, 0.0, 0.03), 0.05)
    assert outcome.reason in ("success", "collision", "slipped", "empty")
    with pytest.raises(ValueError, match="floating only"):
        execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, mode="arm")
    with pytest.raises(ValueError, match="kind"):
        execute_candidate(box_world, "four_finger", top_down_grasp(0.0, 0.0, BOX), 0.02)


def test_trials_are_deterministic(box_world) -> None:
    a = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, record=True)
    b = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, record=True)
    assert a.to_dict() == b.to_dict() and a.trace.allclose(b.trace)


def test_eval_runs_each_gpa_grasp_on_its_own_hand() -> None:
    from sim.evaluate import EvalConfig, run_round

    with pytest.raises(ValueError, match="floating only"):
        EvalConfig(kind="single", planner="suction", mode="arm")
    EvalConfig(kind="single", planner="bbox", mode="arm")  # two fingers run on the arm
    config = EvalConfig(kind="single", rounds=1, planner="suction", mode="floating", max_attempts=1)
    rows = run_round(config, 0).rows
    assert len(rows) == 1 and rows[0]["key"].startswith("sc:")
    # the cup lifts the single object of round 0 (the Panda would close on the cup's 2 cm "width")
    assert rows[0]["success"] and rows[0]["reason"] == "success", rows[0]
