"""The project's suction cup and three-finger hand in pybullet: they load, hold, and break."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.scene import SceneObject
from core.transforms import make_transform
from sim.bullet import connect_direct
from sim.execute_kinds import SuctionSimConfig, execute_candidate, execute_suction
from sim.hands import (
    ARM_SUCTION_ROBOT_URDF,
    ARM_THREE_FINGER_ROBOT_URDF,
    SUCTION_ROBOT_URDF,
    SUCTION_URDF,
    THREE_FINGER_ROBOT_URDF,
    THREE_FINGER_URDF,
    mounted_urdf_path,
    replay_configuration,
    resolve_robot_urdf,
)
from sim.world import build_world
from tests.sim.conftest import BOX, TOP_DOWN, top_down_grasp
from tests.utils import box_scene


@pytest.fixture(scope="module")
def ball_world():
    """pybullet_data's sphere_small (radius 30 mm at scale 1) alone on the table."""
    scene = dataclasses.replace(box_scene(), objects=(
        SceneObject(id=1, urdf="pybullet_data:sphere_small.urdf", scale=1.0, T_world_obj=make_transform(t=[0, 0, 0.03])),
    ))
    world = build_world(scene, source="objects")
    try:
        yield world
    finally:
        world.close()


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


def test_two_fingers_go_to_the_panda_and_an_unknown_kind_is_refused(box_world) -> None:
    outcome = execute_candidate(box_world, "two_finger", top_down_grasp(0.0, 0.0, 0.03), 0.05)
    assert outcome.reason in ("success", "collision", "slipped", "empty")
    with pytest.raises(ValueError, match="kind"):
        execute_candidate(box_world, "four_finger", top_down_grasp(0.0, 0.0, BOX), 0.02)
    with pytest.raises(ValueError, match="mode"):
        execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, mode="flying")


def test_the_mounted_urdfs_put_each_tool_on_the_panda_flange() -> None:
    client = connect_direct()
    try:
        for tool, root, joints in (("suction", "cup", 7), ("three_finger", "palm", 13)):
            body = client.loadURDF(str(mounted_urdf_path(tool)), useFixedBase=True)
            n = client.getNumJoints(body)
            links = {client.getJointInfo(body, j)[12].decode(): j for j in range(n)}
            movable = [j for j in range(n) if client.getJointInfo(body, j)[2] != client.JOINT_FIXED]
            assert len(movable) == joints and "panda_hand" not in links and "panda_leftfinger" not in links
            flange = client.getLinkState(body, links["panda_link8"], computeForwardKinematics=True)
            tool_link = client.getLinkState(body, links[root], computeForwardKinematics=True)
            np.testing.assert_allclose(tool_link[4], flange[4], atol=1e-9)  # the tool's face on the flange
            turn = Rotation.from_quat(flange[5]).inv() * Rotation.from_quat(tool_link[5])
            np.testing.assert_allclose(turn.as_rotvec(), [0.0, 0.0, -np.pi / 4], atol=1e-6)  # the hand's mount
    finally:
        client.disconnect()
    assert resolve_robot_urdf(ARM_SUCTION_ROBOT_URDF) == mounted_urdf_path("suction")


def test_suction_on_the_arm_holds_the_cube_and_records_the_arm(box_world) -> None:
    outcome = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, mode="arm", record=True)
    assert outcome.success and outcome.mode == "arm" and outcome.phase == "lift", outcome.detail
    assert outcome.lifted_object == 1 and outcome.grasped_object == 1 and outcome.rise >= 0.10
    trace = outcome.trace
    assert trace.mode == "arm" and trace.robot_urdf == ARM_SUCTION_ROBOT_URDF
    assert np.all(np.isfinite(trace.arm_joints)) and np.ptp(trace.arm_joints, axis=0).max() > 0.1  # the arm moved
    np.testing.assert_allclose(trace.T_world_base[0], box_world.scene.T_world_robot)
    # the replay's joint values: the 7 arm joints (the cup has none)
    np.testing.assert_array_equal(replay_configuration("arm", trace.arm_joints[-1], trace.fingers[-1], 7),
                                  trace.arm_joints[-1])


def test_the_seal_breaks_on_the_arm_as_floating(box_world) -> None:
    overhang = execute_candidate(box_world, "suction", top_down_grasp(0.02, 0.0, BOX), 0.02, mode="arm")
    assert overhang.reason == "empty" and overhang.mode == "arm" and "no seal" in overhang.detail
    assert overhang.phase == "close" and "disc" in overhang.detail
    weak = SuctionSimConfig(vacuum_pressure=2000.0)  # 0.63 N: less than the cube's weight
    broken = execute_suction(box_world, top_down_grasp(0.0, 0.0, BOX), suction=weak, mode="arm")
    assert broken.reason == "slipped" and broken.dropped and "seal broke" in broken.detail
    assert broken.grasped_object == 1 and broken.rise < 0.10


def test_three_fingers_on_the_arm_grasp_a_ball_below_its_equator(ball_world) -> None:
    # the 60 mm ball (centre 30 mm up); contacts 5 mm below the equator on a 55 mm circle
    for mode in ("arm", "floating"):
        outcome = execute_candidate(ball_world, "three_finger", top_down_grasp(0.0, 0.0, 0.025), 0.055, mode=mode,
                                    record=True)
        assert outcome.success and outcome.mode == mode, outcome.detail
        assert outcome.lifted_object == 1 and outcome.rise >= 0.10
        trace = outcome.trace
        assert trace.robot_urdf == (ARM_THREE_FINGER_ROBOT_URDF if mode == "arm" else THREE_FINGER_ROBOT_URDF)
        assert trace.fingers[-1, 0] > trace.fingers[0, 0] + 0.1  # the fingers closed
    arm = execute_candidate(ball_world, "three_finger", top_down_grasp(0.0, 0.0, 0.025), 0.055,
                                           mode="arm", record=True).trace
    trace_joints = replay_configuration("arm", arm.arm_joints[-1], arm.fingers[-1], 13)
    np.testing.assert_array_equal(trace_joints[:7], arm.arm_joints[-1])
    np.testing.assert_array_equal(trace_joints[7:], np.tile(arm.fingers[-1], 3))


def test_a_hand_that_hits_the_object_on_the_way_down_reports_the_collision_like_the_panda(box_world) -> None:
    # the cup aimed 25 mm inside the cube: it meets the top face 25 mm early (the window is 12 mm)
    outcome = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX - 0.025), 0.02, mode="arm")
    assert outcome.reason == "collision" and outcome.phase == "approach", outcome.detail
    assert outcome.touched == ("obj_1",) and 0.020 <= outcome.height <= 0.026
    assert outcome.sentence() == "Collided with obj_1 at 2 cm above the grasp during the approach"
    assert "cup touched obj_1" in outcome.detail


def test_trials_are_deterministic(box_world) -> None:
    a = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, record=True)
    b = execute_candidate(box_world, "suction", top_down_grasp(0.0, 0.0, BOX), 0.02, record=True)
    assert a.to_dict() == b.to_dict() and a.trace.allclose(b.trace)


def test_eval_runs_each_gpa_grasp_on_its_own_hand() -> None:
    from sim.evaluate import EvalConfig, run_round

    with pytest.raises(ValueError, match="unknown planner"):
        EvalConfig(kind="single", planner="four_finger", mode="arm")
    EvalConfig(kind="single", planner="suction", mode="arm")  # every hand runs on the arm
    config = EvalConfig(kind="single", rounds=1, planner="suction", mode="floating", max_attempts=1)
    rows = run_round(config, 0).rows
    assert len(rows) == 1 and rows[0]["key"].startswith("sc:")
    # the cup lifts the single object of round 0 (the Panda would close on the cup's 2 cm "width")
    assert rows[0]["success"] and rows[0]["reason"] == "success", rows[0]


def test_flatness_is_measured_about_the_face_plane_not_along_the_approach() -> None:
    from sim.execute_kinds import flatness_spread

    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    disc = np.vstack([[0.0, 0.0, 0.0], np.column_stack([0.0095 * np.cos(angles), 0.0095 * np.sin(angles), np.zeros(8)])])
    turn = Rotation.from_euler("x", 15, degrees=True).as_matrix()
    assert flatness_spread(disc @ turn.T) < 1e-12  # a flat face at any tilt
    # the centre 3 mm proud (a bump): by symmetry the fit stays parallel, 1/3 mm up: 2.67 + 0.33 mm
    bumped = disc.copy()
    bumped[0, 2] = 0.003
    assert abs(flatness_spread(bumped @ turn.T) - 0.003) < 1e-9


def test_a_flat_face_seals_under_a_tilted_approach_and_a_small_ball_does_not(box_world) -> None:
    # 10 deg off the top face's normal (within the 20 deg seal angle): the depth spread along the
    # approach would read 2 x 9.5 mm x tan 10 deg = 3.3 mm, the face itself is flat
    tilted = top_down_grasp(0.0, 0.0, BOX)
    tilted[:3, :3] = Rotation.from_euler("x", 10, degrees=True).as_matrix() @ TOP_DOWN
    assert execute_candidate(box_world, "suction", tilted, 0.02).success
    scene = dataclasses.replace(box_scene(), objects=(
        SceneObject(id=1, urdf="pybullet_data:sphere_small.urdf", scale=0.5, T_world_obj=make_transform(t=[0, 0, 0.015])),
    ))
    with build_world(scene, source="objects") as world:
        # a 15 mm ball: its cap under the 9.5 mm rim rises 3.4 mm (r^2 / 2R ~ 3 mm about the best plane)
        outcome = execute_candidate(world, "suction", top_down_grasp(0.0, 0.0, 0.03), 0.02)
    assert outcome.reason == "empty" and "face not flat under the cup" in outcome.detail, outcome.detail
