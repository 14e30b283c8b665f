"""Grasp execution in both modes: the issue's hand-computed cases, failure reasons, determinism."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.scene import SceneObject
from core.scene_io import save_scene
from core.transforms import make_transform
from sim.execute import REASONS, ExecuteConfig, GraspOutcome, execute_grasp
from sim.robot import T_HAND_GRASP, RobotConfig
from sim.world import World, build_world
from tests.sim.conftest import BOX, top_down_grasp
from tests.utils import box_scene

MODES = ("floating", "arm")
ACROSS_BOX = top_down_grasp(0.0, 0.0, BOX / 2)
OPEN = BOX + 0.02  # m, an opening 1 cm wider than the cube on each side  # centre of the cube, closing across two faces


@pytest.mark.parametrize("mode", MODES)
def test_top_down_grasp_across_box_succeeds(box_world: World, mode: str) -> None:
    outcome = execute_grasp(box_world, ACROSS_BOX, OPEN, mode=mode)
    assert outcome.reason == "success", outcome.detail
    assert outcome.success and outcome.lifted_object == 1 and outcome.target_object == 1
    assert outcome.rise >= ExecuteConfig().success_rise
    assert outcome.mode == mode and outcome.steps > 0
    assert re.fullmatch(r"Lifted obj_1 by 1[45] cm", outcome.sentence())  # lifted 15 cm


@pytest.mark.parametrize("mode", MODES)
def test_grasp_in_empty_air_is_empty(box_world: World, mode: str) -> None:
    outcome = execute_grasp(box_world, top_down_grasp(0.15, 0.15, 0.1), BOX, mode=mode)
    assert outcome.reason == "empty" and not outcome.success
    assert outcome.sentence() == "Closed on nothing" and outcome.phase == "close"


@pytest.mark.parametrize("mode", MODES)
def test_grasp_under_table_collides_or_is_unreachable(box_world: World, mode: str) -> None:
    outcome = execute_grasp(box_world, top_down_grasp(0.05, 0.05, -0.1), BOX, mode=mode)
    assert outcome.reason in ("collision", "unreachable")


@pytest.mark.parametrize("mode", MODES)
def test_pose_two_metres_away_is_unreachable(box_world: World, mode: str) -> None:
    outcome = execute_grasp(box_world, top_down_grasp(2.0, 0.0, 0.1), BOX, mode=mode)
    assert outcome.reason == "unreachable"
    expected = "no IK solution within 5 mm / 3 deg" if mode == "arm" else "outside the Panda's reach from T_world_robot"
    assert outcome.sentence() == f"Unreachable: {expected}"


def test_fingers_landing_on_the_box_top_collide_and_say_where(box_world: World) -> None:
    # Opening 1 cm < 5 cm: the fingertips hit the top face, 2.5 cm above the cube's centre.
    outcome = execute_grasp(box_world, ACROSS_BOX, 0.01, mode="floating")
    assert outcome.reason == "collision" and outcome.phase == "approach"
    assert outcome.touched == ("obj_1",)
    assert outcome.height is not None and 0.01 < outcome.height < BOX
    assert "obj_1" in outcome.detail and "panda_" in outcome.detail and "above the grasp pose" in outcome.detail
    assert re.fullmatch(r"Collided with obj_1 at \d+ (cm|mm) above the grasp during the approach", outcome.sentence())


AIR = top_down_grasp(0.15, 0.15, 0.1)  # nothing within reach of the fingers


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(("width", "opening"), [(0.03, 0.03), (0.0615, 0.0615), (0.08, 0.08), (0.095, 0.08), (-0.01, 0.0)])
def test_the_hand_opens_to_exactly_the_width_clipped_to_80_mm(
    box_world: World, mode: str, width: float, opening: float
) -> None:
    outcome = execute_grasp(box_world, AIR, width, mode=mode, record=True)
    assert outcome.trace is not None
    at_pregrasp = outcome.trace.fingers[0]  # the frame captured once the fingers are set
    assert at_pregrasp.sum() == pytest.approx(opening, abs=1e-9)
    np.testing.assert_allclose(at_pregrasp, opening / 2, atol=1e-9)


def _pad_points_on_grasp_y(world: World, T_world_grasp: np.ndarray) -> list[float]:
    """Grasp-frame y of each finger pad's surface point nearest the grasp centre, m."""
    hand = world.robots["floating"]
    client = world.client
    probe = client.createCollisionShape(client.GEOM_SPHERE, radius=1e-4)
    T_grasp_world = np.linalg.inv(T_world_grasp)
    ys = []
    for link in hand.finger_links:
        points = client.getClosestPoints(
            bodyA=hand.body, bodyB=-1, distance=0.2, linkIndexA=link,
            collisionShapeB=probe, collisionShapePositionB=T_world_grasp[:3, 3].tolist(),
        )
        ys.append(float((T_grasp_world[:3, :3] @ np.asarray(points[0][5]) + T_grasp_world[:3, 3])[1]))
    return ys


def test_pad_gap_at_the_pregrasp_is_the_width(box_world: World) -> None:
    """Measured geometrically: a grasp 10 cm under the table leaves the hand at its pregrasp
    (touching the table), fingers open. The pads' gap follows the width one to one, within
    the ~1 mm each finger's collision shape stands proud of its pad plane: no clearance added."""
    T_world_grasp = top_down_grasp(0.2, 0.1, -0.1 + 0.005)
    T_world_pregrasp = T_world_grasp @ make_transform(t=[0.0, 0.0, -ExecuteConfig().pregrasp_distance])
    offsets = []
    for width in (0.02, 0.05, 0.075):
        outcome = execute_grasp(box_world, T_world_grasp, width, mode="floating")
        assert outcome.reason == "collision" and outcome.phase == "pregrasp" and outcome.touched == ("table",)
        assert outcome.sentence() == "Collided with the table at the pregrasp"
        left, right = _pad_points_on_grasp_y(box_world, T_world_pregrasp)
        offsets.append(abs(left - right) - width)
    assert max(offsets) - min(offsets) < 2e-4  # slope 1: the gap is the width plus a constant
    assert all(abs(offset) < 3e-3 for offset in offsets)  # and that constant is the pads' shape


@pytest.mark.parametrize(("width", "reason"), [(BOX - 0.004, "collision"), (BOX + 0.006, "success")])
def test_an_opening_just_narrower_than_the_cube_collides_just_wider_lifts(
    box_world: World, width: float, reason: str
) -> None:
    assert execute_grasp(box_world, ACROSS_BOX, width, mode="floating").reason == reason


def test_nan_width_is_unreachable(box_world: World) -> None:
    outcome = execute_grasp(box_world, ACROSS_BOX, float("nan"), mode="floating")
    assert outcome.reason == "unreachable" and outcome.phase == "plan"


def test_no_friction_slips(box_world: World) -> None:
    outcome = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="floating", friction_scale=1e-3)
    assert outcome.reason == "slipped" and outcome.rise < ExecuteConfig().success_rise
    assert outcome.grasped_object == 1 and outcome.sentence().startswith("Slipped: obj_1 ")


def test_lifting_the_object_another_segment_names_is_wrong_object() -> None:
    scene = box_scene()
    objects = (
        SceneObject(1, "pybullet_data:cube_small.urdf", 1.0, make_transform(t=[0.0, 0.0, BOX / 2])),
        SceneObject(2, "pybullet_data:cube_small.urdf", 1.0, make_transform(t=[0.0, 0.2, BOX / 2])),
    )
    # The segmentation claims cube 1's pixels show object 2.
    segmentation = np.where(scene.segmentation == 1, 2, 0).astype(np.int32)
    mislabeled = type(scene)(**{**scene.__dict__, "objects": objects, "segmentation": segmentation})
    with build_world(mislabeled) as world:
        outcome = execute_grasp(world, ACROSS_BOX, OPEN, mode="floating")
    assert outcome.reason == "wrong_object"
    assert outcome.lifted_object == 1 and outcome.target_object == 2 and not outcome.success
    assert re.fullmatch(r"Lifted obj_1 instead of obj_2 by 1[45] cm", outcome.sentence())


def _outcome(reason: str, **fields: object) -> GraspOutcome:
    base = dict(success=reason == "success", reason=reason, mode="arm", target_object=3, lifted_object=None,
                rise=0.0, steps=10)
    return GraspOutcome(**{**base, **fields})


@pytest.mark.parametrize(
    ("outcome", "sentence"),
    [
        (_outcome("success", lifted_object=3, rise=0.1504, phase="lift"), "Lifted obj_3 by 15 cm"),
        (_outcome("wrong_object", lifted_object=2, rise=0.149, phase="lift"), "Lifted obj_2 instead of obj_3 by 15 cm"),
        (_outcome("collision", phase="approach", touched=("obj_3",), height=0.0412),
         "Collided with obj_3 at 4 cm above the grasp during the approach"),
        (_outcome("collision", phase="approach", touched=("obj_2", "obj_3", "table"), height=0.006),
         "Collided with obj_2, obj_3 and the table at 6 mm above the grasp during the approach"),
        (_outcome("collision", phase="approach", touched=("obj_1",), height=0.00996),
         "Collided with obj_1 at 1 cm above the grasp during the approach"),
        (_outcome("collision", phase="pregrasp", touched=("table",), height=0.1), "Collided with the table at the pregrasp"),
        (_outcome("empty", phase="close"), "Closed on nothing"),
        (_outcome("slipped", phase="lift", grasped_object=2, rise=0.031), "Slipped: obj_2 rose only 3 cm"),
        (_outcome("slipped", phase="lift", grasped_object=2, rise=0.012, dropped=True),
         "Slipped: obj_2 fell out of the fingers (rose 1 cm)"),
        (_outcome("unreachable", phase="plan", detail="no IK solution within 5 mm / 3 deg"),
         "Unreachable: no IK solution within 5 mm / 3 deg"),
    ],
)
def test_outcome_sentences(outcome: GraspOutcome, sentence: str) -> None:
    assert outcome.sentence() == sentence
    assert outcome.to_dict()["sentence"] == sentence
    assert json.loads(json.dumps(outcome.to_dict()))["touched"] == list(outcome.touched)


def test_hand_grasp_frame_puts_the_pads_across_grasp_y(box_world: World) -> None:
    """T_hand_grasp: the pads face each other at ±width/2 along grasp y, centred on the origin."""
    hand = box_world.begin_trial("floating")
    T_world_grasp = top_down_grasp(0.3, -0.3, 0.3)
    width = 0.06
    hand.teleport(T_world_grasp @ np.linalg.inv(T_HAND_GRASP))
    hand.set_fingers(width)
    np.testing.assert_allclose(hand.T_world_tcp(), T_world_grasp, atol=1e-9)
    client = box_world.client
    probe = client.createCollisionShape(client.GEOM_SPHERE, radius=1e-4)
    T_grasp_world = np.linalg.inv(T_world_grasp)
    for link, side in zip(hand.finger_links, (1.0, -1.0)):
        points = client.getClosestPoints(
            bodyA=hand.body, bodyB=-1, distance=0.1, linkIndexA=link,
            collisionShapeB=probe, collisionShapePositionB=T_world_grasp[:3, 3].tolist(),
        )
        on_pad = T_grasp_world[:3, :3] @ np.asarray(points[0][5]) + T_grasp_world[:3, 3]
        assert on_pad[1] == pytest.approx(side * width / 2, abs=1.5e-3)  # closing axis = grasp y
        assert abs(on_pad[0]) < 2e-3 and abs(on_pad[2]) < 2e-3  # pad centred on the origin


def test_same_seed_same_outcome_and_trace(box_world: World) -> None:
    first = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="floating", seed=3, record=True)
    execute_grasp(box_world, top_down_grasp(0.004, 0.0, 0.03), BOX, mode="floating", seed=4)
    again = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="floating", seed=3, record=True)
    with build_world(box_scene()) as fresh:
        fresh_run = execute_grasp(fresh, ACROSS_BOX, OPEN, mode="floating", seed=3, record=True)
    assert first.to_dict() == again.to_dict() == fresh_run.to_dict()
    assert first.trace is not None and again.trace is not None and fresh_run.trace is not None
    assert first.trace.allclose(again.trace, atol=1e-6)
    assert first.trace.allclose(fresh_run.trace, atol=1e-6)


def test_arm_mode_is_deterministic_too(box_world: World) -> None:
    a = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="arm", seed=1, record=True)
    b = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="arm", seed=1, record=True)
    assert a.to_dict() == b.to_dict() and a.trace.allclose(b.trace, atol=1e-6)
    assert np.all(np.isfinite(a.trace.arm_joints))


def test_outcome_is_json_ready(box_world: World) -> None:
    outcome = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="floating")
    data = json.loads(json.dumps(outcome.to_dict()))
    assert data["reason"] in REASONS and "trace" not in data


def test_configs_validate_fields() -> None:
    with pytest.raises(ValueError, match=r"ExecuteConfig\.lift_height"):
        ExecuteConfig(lift_height=-1.0)
    with pytest.raises(ValueError, match=r"ExecuteConfig\.success_rise"):
        ExecuteConfig(lift_height=0.05, success_rise=0.1)
    with pytest.raises(ValueError, match=r"RobotConfig\.finger_force"):
        RobotConfig(finger_force=0.0)


GRASPLAB = str(Path(sys.executable).parent / "grasplab")


def _grasplab(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([GRASPLAB, *args], capture_output=True, text=True, check=False)


def test_sim_cli_runs_a_plan_and_prints_clean_json(tmp_path: Path) -> None:
    scene_dir = save_scene(box_scene(), tmp_path / "box")
    plan = {
        "scene": "box",
        "planner": "hand",
        "grasps": [
            {"key": "across", "kind": "two_finger", "T_world_grasp": ACROSS_BOX.tolist(), "width": OPEN},
            {"key": "air", "kind": "two_finger", "T_world_grasp": top_down_grasp(0.15, 0.15, 0.1).tolist(), "width": BOX},
        ],
    }
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    run = _grasplab("sim", str(scene_dir), "--plan", str(tmp_path / "plan.json"), "--top", "2",
                    "--mode", "floating", "--trace", str(tmp_path / "t.npz"))
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert [g["reason"] for g in result["grasps"]] == ["success", "empty"]
    assert result["summary"] == {"attempts": 2, "successes": 1, "reasons": {"success": 1, "empty": 1}}
    assert all(Path(g["trace"]).is_file() for g in result["grasps"])


def test_sim_cli_rejects_a_bad_plan_in_one_line(tmp_path: Path) -> None:
    scene_dir = save_scene(box_scene(), tmp_path / "box")
    bad = {"grasps": [{"key": "k", "T_world_grasp": [[1, 0, 0, 0]], "width": 0.05}]}
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    run = _grasplab("sim", str(scene_dir), "--plan", str(tmp_path / "bad.json"))
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.strip().splitlines()[-1].startswith("grasplab: error: bad.json: grasps[0].T_world_grasp")


def test_trial_after_a_trial_equals_a_fresh_world_in_a_packed_scene() -> None:
    """Contact caches and sleep states must not leak from one trial into the next."""
    from sim.scenegen import SceneGenConfig, generate_scene

    scene = generate_scene(SceneGenConfig(kind="packed", noise=None), seed=0)
    first, second = (obj.T_world_obj[:3, 3] for obj in scene.objects[:2])
    grasp_a = top_down_grasp(first[0], first[1], first[2] + 0.01)
    grasp_b = top_down_grasp(second[0], second[1], second[2] + 0.01)
    with build_world(scene) as fresh:
        alone = execute_grasp(fresh, grasp_b, 0.04, mode="floating", record=True)
    with build_world(scene) as world:
        execute_grasp(world, grasp_a, 0.04, mode="floating")
        after = execute_grasp(world, grasp_b, 0.04, mode="floating", record=True)
    assert alone.to_dict() == after.to_dict()
    assert alone.trace.allclose(after.trace, atol=1e-6)


def test_simulate_grasp_builds_runs_and_records() -> None:
    from sim.execute import simulate_grasp

    outcome = simulate_grasp(box_scene(), ACROSS_BOX, OPEN, mode="floating")
    assert outcome.reason == "success" and outcome.trace is not None
    assert outcome.trace.outcome == outcome.to_dict()
