"""Replay of the project hands on the Panda arm (issue 14): the mounted URDFs load in the browser's
URDF loader with the arm's and the tool's joints, and a real arm trial's trace poses them."""

from __future__ import annotations

import numpy as np

from app.replay import robot_configuration, robot_urdf
from sim.execute_kinds import execute_candidate
from sim.hands import ARM_SUCTION_ROBOT_URDF, ARM_THREE_FINGER_ROBOT_URDF
from sim.world import build_world
from tests.sim.conftest import top_down_grasp
from tests.utils import box_scene

ARM_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def test_the_mounted_hands_load_for_the_replay_with_arm_and_tool_joints() -> None:
    cup, hand = robot_urdf(ARM_SUCTION_ROBOT_URDF), robot_urdf(ARM_THREE_FINGER_ROBOT_URDF)
    assert cup.actuated_joint_names == ARM_JOINTS
    assert hand.actuated_joint_names == ARM_JOINTS + [
        f"finger{i}_{p}_joint" for i in range(3) for p in ("proximal", "distal")]
    assert "cup" in cup.link_map and "panda_hand" not in cup.link_map


def test_an_arm_trial_of_the_three_finger_hand_replays_with_its_joints() -> None:
    with build_world(box_scene()) as world:
        outcome = execute_candidate(world, "three_finger", top_down_grasp(0.0, 0.0, 0.03), 0.06, mode="arm",
                                    record=True)
    trace = outcome.trace
    assert outcome.success and trace.robot_urdf == ARM_THREE_FINGER_ROBOT_URDF, outcome.detail
    urdf = robot_urdf(trace.robot_urdf)
    last = trace.n_frames - 1
    cfg = robot_configuration(trace, last, len(urdf.actuated_joint_names))
    np.testing.assert_array_equal(cfg, np.concatenate([trace.arm_joints[last], np.tile(trace.fingers[last], 3)]))
    # the replayed URDF's forward kinematics puts the palm where the simulator had it
    urdf.update_cfg(cfg)
    T_base_palm = urdf.get_transform("palm", urdf.base_link)
    T_world_palm = trace.T_world_base[last] @ T_base_palm
    T_world_tcp = T_world_palm.copy()
    T_world_tcp[:3, 3] += T_world_palm[:3, 2] * 0.095
    lifted = top_down_grasp(0.0, 0.0, 0.03 + 0.15)
    assert np.linalg.norm(T_world_tcp[:3, 3] - lifted[:3, 3]) < 0.01
