"""Run one grasp in a World: pregrasp, approach, close, lift, hold; return the outcome.

The protocol follows VGN's ``execute_grasp`` (Breyer et al. 2020), with the
figures of issue 8:

1. Plan: the pregrasp is ``pregrasp_distance`` back along the grasp's approach
   axis (grasp z), the lift pose ``lift_height`` above the grasp in world z. In
   arm mode every waypoint needs an IK solution whose forward kinematics is
   within 5 mm and 3° of the target, else ``unreachable``.
2. The robot is placed at the pregrasp with the fingers open to exactly the
   grasp's ``width`` (the opening the planner chose, clipped to the hand's 0-80 mm).
   Any contact there is a ``collision``.
3. Approach in a straight line; a contact before the grasp pose is reached is a
   ``collision``, recorded with what was touched and how far above the grasp pose
   (along the approach axis) the hand was.
4. Close with a bounded force. No object touched by both fingers is ``empty``.
5. Lift and hold. The grasp succeeds when an object between the fingers has
   risen at least ``success_rise``; otherwise it ``slipped``. A success that
   lifted another object than the one under the grasp centre is
   ``wrong_object`` (see ``World.object_under``).

The floating hand has no arm, so instead of IK it checks that every waypoint lies
within the Panda's 855 mm reach of its shoulder at ``scene.T_world_robot``;
outside it the grasp is ``unreachable`` in both modes.

Every duration is a step count at the world's fixed ``dt``. ``GraspOutcome.sentence()``
says what happened in words ("Collided with obj_3 at 4 cm above the grasp during the
approach"); objects are named ``obj_<scene object id>``.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from core.scene import Scene
from core.transforms import make_transform
from sim.robot import (
    HOME_JOINTS,
    MAX_WIDTH,
    T_GRASP_HAND,
    FloatingHand,
    PandaArm,
    within_reach,
)
from sim.trace import TRACE_HZ, SimTrace, TraceRecorder
from sim.world import World, build_world

FLIP_ABOUT_APPROACH = np.diag([-1.0, -1.0, 1.0, 1.0])  # rotation by pi about grasp z
REASONS = ("success", "unreachable", "collision", "empty", "slipped", "wrong_object")


@dataclass(frozen=True)
class ExecuteConfig:
    """The grasp protocol's distances and durations.

    Attributes:
        pregrasp_distance: pregrasp offset back along the approach axis, m (issue 8: 10 cm).
        lift_height: lift in world z, m (issue 8: 15 cm).
        success_rise: rise of a held object that counts as success, m (issue 8: 10 cm).
        approach_steps: steps of the straight approach (0.5 s at 1/240 s).
        close_steps: steps given to the fingers to close (0.25 s; the Panda's
            fingers move at up to 0.2 m/s, panda.urdf).
        lift_steps: steps of the lift (0.5 s).
        hold_steps: steps held at the top before the test (0.25 s).
        settle_steps: steps after each motion for the controllers to converge.
        waypoint_spacing: arm-mode IK waypoint spacing along a straight motion, m.
        contact_distance: a robot contact closer than this counts, m (0 = touching).
        frame_hz: trace frame rate in sim time, Hz (issue 8: 30 Hz).
    """

    pregrasp_distance: float = 0.10
    lift_height: float = 0.15
    success_rise: float = 0.10
    approach_steps: int = 120
    close_steps: int = 60
    lift_steps: int = 120
    hold_steps: int = 60
    settle_steps: int = 12
    waypoint_spacing: float = 0.02
    contact_distance: float = 0.0
    frame_hz: float = TRACE_HZ

    def __post_init__(self) -> None:
        for name in ("pregrasp_distance", "lift_height", "success_rise", "waypoint_spacing", "frame_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ExecuteConfig.{name}: expected a positive number, got {getattr(self, name)}")
        for name in ("approach_steps", "close_steps", "lift_steps", "hold_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"ExecuteConfig.{name}: expected at least 1 step, got {getattr(self, name)}")
        if self.settle_steps < 0:
            raise ValueError(f"ExecuteConfig.settle_steps: expected >= 0, got {self.settle_steps}")
        if self.success_rise > self.lift_height:
            raise ValueError("ExecuteConfig.success_rise: expected at most lift_height")


PHASES = ("plan", "pregrasp", "approach", "close", "lift")  # where a trial ended
TABLE_NAME = "table"


def object_name(object_id: int) -> str:
    """The name outcomes give a scene object: ``obj_<id>``."""
    return f"obj_{object_id}"


def _distance_text(metres: float) -> str:
    """``4 cm`` from 1 cm up, ``7 mm`` below (never negative; rounded before the unit is chosen)."""
    millimetres = round(1000.0 * max(float(metres), 0.0))
    return f"{round(millimetres / 10)} cm" if millimetres >= 10 else f"{millimetres} mm"


def _touched_text(names: tuple[str, ...]) -> str:
    """``obj_3``, ``obj_3 and the table``, ``obj_2, obj_3 and the table``."""
    words = ["the table" if name == TABLE_NAME else name for name in names] or ["something"]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


@dataclass(frozen=True)
class GraspOutcome:
    """The result of one trial.

    Attributes:
        success: True when the target object was lifted and held.
        reason: one of ``REASONS``.
        mode: "arm" or "floating".
        target_object: scene object id under the grasp centre, or None.
        lifted_object: id of the object held up at the end, or None.
        rise: how far the held (or most-risen touched) object rose, m.
        steps: physics steps run.
        detail: a short technical note: which phase, which robot link touched which
            body (``obj_<id>`` or ``table``) and where.
        phase: where the trial ended, one of ``PHASES`` ("plan" for ``unreachable``).
        touched: names of the bodies the robot collided with (``collision`` only).
        height: for a ``collision``, how far above the grasp pose the hand's grasp
            frame was, along the approach axis, m (the pregrasp distance at the pregrasp).
        grasped_object: id of the object the fingers closed on, or None.
        dropped: for ``slipped``, the object left the fingers before the hold ended.
        trace: the SimTrace, when recorded (not part of ``to_dict``).
    """

    success: bool
    reason: str
    mode: str
    target_object: int | None
    lifted_object: int | None
    rise: float
    steps: int
    detail: str = ""
    phase: str = ""
    touched: tuple[str, ...] = ()
    height: float | None = None
    grasped_object: int | None = None
    dropped: bool = False
    trace: SimTrace | None = field(default=None, repr=False, compare=False)

    def sentence(self) -> str:
        """What happened, in one sentence without a full stop, e.g. "Lifted obj_3 by 15 cm"."""
        grasped = object_name(self.grasped_object) if self.grasped_object is not None else "the object"
        if self.reason == "success" and self.lifted_object is not None:
            return f"Lifted {object_name(self.lifted_object)} by {_distance_text(self.rise)}"
        if self.reason == "wrong_object" and self.lifted_object is not None:
            aimed = object_name(self.target_object) if self.target_object is not None else "another object"
            return f"Lifted {object_name(self.lifted_object)} instead of {aimed} by {_distance_text(self.rise)}"
        if self.reason == "collision":
            what = _touched_text(self.touched)
            if self.phase == "pregrasp":
                return f"Collided with {what} at the pregrasp"
            where = f"at {_distance_text(self.height)} above the grasp" if self.height is not None else ""
            return " ".join(part for part in (f"Collided with {what}", where, f"during the {self.phase}") if part)
        if self.reason == "empty":
            return "Closed on nothing"
        if self.reason == "slipped":
            if self.dropped:
                return f"Slipped: {grasped} fell out of the fingers (rose {_distance_text(self.rise)})"
            return f"Slipped: {grasped} rose only {_distance_text(self.rise)}"
        if self.reason == "unreachable":
            return f"Unreachable: {self.detail}" if self.detail else "Unreachable"
        return self.reason

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of everything but the trace, with the ``sentence``."""
        data = asdict(self)
        data.pop("trace")
        data["rise"] = round(float(self.rise), 9)
        data["touched"] = list(self.touched)
        data["height"] = None if self.height is None else round(float(self.height), 9)
        data["sentence"] = self.sentence()
        return data


class _Trial:
    """One running trial: steps the world, records frames, watches for contacts."""

    def __init__(self, world: World, robot: FloatingHand | PandaArm, config: ExecuteConfig, record: bool):
        self.world = world
        self.robot = robot
        self.config = config
        self.steps = 0
        every = max(1, round(1.0 / (config.frame_hz * world.config.dt)))
        self.recorder = TraceRecorder(world, robot, every) if record else None

    def capture(self, force: bool = False) -> None:
        if self.recorder is not None:
            self.recorder.capture(self.steps, force=force)

    def step(self) -> None:
        self.world.step()
        self.steps += 1
        self.capture()

    def robot_contacts(self) -> dict[int, set[int]]:
        """Bodies touching the robot now (within ``contact_distance``) -> the robot links touching them."""
        robot = self.robot
        links = set(robot.robot_links())
        touching: dict[int, set[int]] = {}
        for c in self.world.client.getContactPoints(bodyA=robot.body):
            if c[3] in links and c[2] != robot.body and c[8] <= self.config.contact_distance:
                touching.setdefault(c[2], set()).add(c[3])
        return touching

    def move_floating(
        self, T_from: np.ndarray, T_to: np.ndarray, steps: int, stop_on_contact: bool
    ) -> dict[int, set[int]]:
        """Drive the floating hand in a straight line; return the contacts (see ``robot_contacts``) if stopped."""
        assert isinstance(self.robot, FloatingHand)
        for k in range(1, steps + 1):
            self.robot.command_hand(_interpolate(T_from, T_to, _smoothstep(k / steps)))
            self.step()
            if stop_on_contact:
                touching = self.robot_contacts()
                if touching:
                    return touching
        return {}

    def move_arm(self, path: list[np.ndarray], steps: int, stop_on_contact: bool) -> dict[int, set[int]]:
        """Drive the arm through joint waypoints (linear in joint space between them)."""
        assert isinstance(self.robot, PandaArm)
        path_array = np.asarray(path)
        segments = len(path_array) - 1
        for k in range(1, steps + 1):
            s = _smoothstep(k / steps) * segments
            i = min(int(s), segments - 1)
            q = path_array[i] + (s - i) * (path_array[i + 1] - path_array[i])
            self.robot.command_arm(q)
            self.step()
            if stop_on_contact:
                touching = self.robot_contacts()
                if touching:
                    return touching
        return {}

    def settle(self, steps: int) -> None:
        for _ in range(steps):
            self.step()


def _smoothstep(t: float) -> float:
    """Ease in and out (zero velocity at both ends), so motions start and stop without a jerk."""
    return t * t * (3.0 - 2.0 * t)


def _interpolate(T_a: np.ndarray, T_b: np.ndarray, s: float) -> np.ndarray:
    """Pose a fraction ``s`` of the way from ``T_a`` to ``T_b`` (translation only, the
    protocol's straight motions keep the orientation)."""
    T = T_b.copy()
    T[:3, 3] = (1.0 - s) * T_a[:3, 3] + s * T_b[:3, 3]
    return T


def _straight_line(T_a: np.ndarray, T_b: np.ndarray, spacing: float) -> list[np.ndarray]:
    """Poses from ``T_a`` to ``T_b`` (both included), at most ``spacing`` apart."""
    n = max(1, int(np.ceil(np.linalg.norm(T_b[:3, 3] - T_a[:3, 3]) / spacing)))
    return [_interpolate(T_a, T_b, k / n) for k in range(n + 1)]


def _plan_arm(
    arm: PandaArm, hand_poses: list[np.ndarray], rng: np.random.Generator
) -> list[np.ndarray] | None:
    """Joint waypoints (7,) for a chain of hand poses, or None when no chain is found.

    The first pose is solved from the home configuration, then from seeded random
    starts; each later pose is warm-started from the one before and must stay within
    ``max_joint_step`` of it, so the arm follows the straight line on one IK branch.
    """
    for _ in range(1 + arm.config.ik_restarts):
        first = arm.solve_ik(hand_poses[0], np.array(HOME_JOINTS), rng)
        if first is None:
            return None
        path = [first]
        for T_world_hand in hand_poses[1:]:
            q = arm.solve_ik(T_world_hand, path[-1])
            if q is None or np.abs(q - path[-1]).max() > arm.config.max_joint_step:
                break
            path.append(q)
        else:
            return path
    return None


def _body_name(world: World, body: int) -> str:
    """``obj_<id>`` for an object, ``table`` for the table, ``body <n>`` otherwise."""
    if body == world.table_body:
        return TABLE_NAME
    obj = world.object_by_body(body)
    return object_name(obj.id) if obj is not None else f"body {body}"


def _link_name(world: World, robot: FloatingHand | PandaArm, link: int) -> str:
    client = world.client
    if link == -1:
        return client.getBodyInfo(robot.body)[0].decode()
    return client.getJointInfo(robot.body, link)[12].decode()


def _touched_names(world: World, touching: dict[int, set[int]]) -> tuple[str, ...]:
    """Names of the touched bodies: objects by id, then the table, then anything else."""
    def order(body: int) -> tuple[int, int]:
        obj = world.object_by_body(body)
        return (0, obj.id) if obj is not None else (1 if body == world.table_body else 2, body)

    return tuple(_body_name(world, body) for body in sorted(touching, key=order))


def _contact_detail(
    world: World, robot: FloatingHand | PandaArm, touching: dict[int, set[int]], phase: str, height: float
) -> str:
    """E.g. ``approach: panda_leftfinger touched obj_3 0.041 m above the grasp pose``."""
    parts = []
    for body, links in sorted(touching.items()):
        link_names = "+".join(sorted(_link_name(world, robot, link) for link in links))
        parts.append(f"{link_names} touched {_body_name(world, body)}")
    return f"{phase}: {', '.join(parts)} {height:.3f} m above the grasp pose"


def execute_grasp(
    world: World,
    T_world_grasp: npt.ArrayLike,
    width: float,
    mode: str = "floating",
    seed: int = 0,
    config: ExecuteConfig | None = None,
    friction_scale: float = 1.0,
    record: bool = False,
) -> GraspOutcome:
    """Run one grasp trial from the world's initial state.

    Args:
        world: the World (its state is restored before the trial).
        T_world_grasp: (4, 4) grasp pose (FORMATS.md grasp frame).
        width: the finger opening, m (``GraspSet.width``): the hand opens to exactly
            this at the pregrasp, clipped to its 0-80 mm.
        mode: "arm" (full Panda at ``scene.T_world_robot``) or "floating" (hand only).
        seed: seeds the IK restarts (and nothing else: physics is deterministic).
        config: the protocol (defaults: ``ExecuteConfig()``).
        friction_scale: multiplies every object's and finger's lateral friction.
        record: also record a SimTrace into ``outcome.trace``.

    Returns:
        GraspOutcome.
    """
    config = config or ExecuteConfig()
    T_world_grasp = np.asarray(T_world_grasp, dtype=np.float64)
    rng = np.random.default_rng(seed)
    robot = world.begin_trial(mode, friction_scale)
    trial = _Trial(world, robot, config, record)
    target = world.object_under(T_world_grasp[:3, 3])
    heights_before = world.object_heights()

    def finish(reason: str, phase: str, lifted: int | None = None, rise: float = 0.0, detail: str = "",
               **extra: Any) -> GraspOutcome:
        outcome = GraspOutcome(
            success=reason == "success",
            reason=reason,
            mode=mode,
            target_object=target,
            lifted_object=lifted,
            rise=rise,
            steps=trial.steps,
            detail=detail,
            phase=phase,
            **extra,
        )
        if trial.recorder is None:
            return outcome
        trial.capture(force=True)
        trace = trial.recorder.finish(T_world_grasp, width, outcome.to_dict())
        return GraspOutcome(**{**outcome.__dict__, "trace": trace})

    def collided(touching: dict[int, set[int]], phase: str) -> GraspOutcome:
        T_world_tcp = robot.T_world_tcp()
        height = float((T_world_grasp[:3, 3] - T_world_tcp[:3, 3]) @ T_world_grasp[:3, 2])
        return finish(
            "collision", phase, detail=_contact_detail(world, robot, touching, phase, height),
            touched=_touched_names(world, touching), height=height,
        )

    T_pregrasp = T_world_grasp @ make_transform(t=[0.0, 0.0, -config.pregrasp_distance])
    T_lift = make_transform(t=[0.0, 0.0, config.lift_height]) @ T_world_grasp
    if not np.isfinite(width):
        return finish("unreachable", "plan", detail=f"the opening {width} is not a number")
    opening = float(np.clip(width, 0.0, MAX_WIDTH))

    if isinstance(robot, PandaArm):
        robot.unpark()
        path = None
        # A two-finger grasp turned by pi about its approach axis is the same grasp:
        # try that twin when the wrist (joint 7 limits) cannot reach the first.
        for T_flip in (np.eye(4), FLIP_ABOUT_APPROACH):
            approach = _straight_line(T_pregrasp @ T_flip, T_world_grasp @ T_flip, config.waypoint_spacing)
            lift = _straight_line(T_world_grasp @ T_flip, T_lift @ T_flip, config.waypoint_spacing)
            path = _plan_arm(robot, [T @ T_GRASP_HAND for T in approach + lift[1:]], rng)
            if path is not None:
                break
        if path is None:
            return finish("unreachable", "plan", detail="no IK solution within 5 mm / 3 deg")
        approach_path, lift_path = path[: len(approach)], path[len(approach) - 1 :]
        robot.set_arm(approach_path[0])
    else:
        hand_targets = (T_pregrasp @ T_GRASP_HAND, T_world_grasp @ T_GRASP_HAND, T_lift @ T_GRASP_HAND)
        if not all(within_reach(world.scene.T_world_robot, T) for T in hand_targets):
            return finish("unreachable", "plan", detail="outside the Panda's reach from T_world_robot")
        robot.teleport(T_pregrasp @ T_GRASP_HAND)
    robot.set_fingers(opening)
    trial.capture(force=True)
    world.client.performCollisionDetection()
    touching = trial.robot_contacts()
    if touching:
        return collided(touching, "pregrasp")

    if isinstance(robot, PandaArm):
        touching = trial.move_arm(approach_path, config.approach_steps, stop_on_contact=True)
    else:
        touching = trial.move_floating(
            T_pregrasp @ T_GRASP_HAND, T_world_grasp @ T_GRASP_HAND, config.approach_steps, True
        )
    if touching:
        return collided(touching, "approach")
    trial.settle(config.settle_steps)

    robot.command_fingers(0.0)
    trial.settle(config.close_steps)
    object_bodies = {obj.body for obj in world.objects}
    between = robot.bodies_between_fingers() & object_bodies
    if not between:
        return finish("empty", "close", detail=f"fingers closed to {robot.opening():.4f} m on nothing")

    if isinstance(robot, PandaArm):
        trial.move_arm(lift_path, config.lift_steps, stop_on_contact=False)
    else:
        trial.move_floating(T_world_grasp @ T_GRASP_HAND, T_lift @ T_GRASP_HAND, config.lift_steps, False)
    trial.settle(config.hold_steps)

    rise = world.object_heights() - heights_before
    held = robot.finger_bodies() & object_bodies
    candidates = [
        (float(rise[i]), obj.id) for i, obj in enumerate(world.objects) if obj.body in held
    ]
    if not candidates:
        grasped_rise, grasped_id = max((float(rise[i]), obj.id) for i, obj in enumerate(world.objects) if obj.body in between)
        return finish(
            "slipped", "lift", rise=grasped_rise, grasped_object=grasped_id, dropped=True,
            detail=f"{object_name(grasped_id)} left the fingers during the lift (rose {grasped_rise:.3f} m)",
        )
    best_rise, best_id = max(candidates)
    if best_rise < config.success_rise:
        return finish(
            "slipped", "lift", rise=best_rise, grasped_object=best_id,
            detail=f"{object_name(best_id)} rose only {best_rise:.3f} m (needs {config.success_rise:.3f} m)",
        )
    if target is not None and best_id != target:
        return finish(
            "wrong_object", "lift", lifted=best_id, rise=best_rise, grasped_object=best_id,
            detail=f"lifted {object_name(best_id)}, aimed at {object_name(target)}",
        )
    return finish("success", "lift", lifted=best_id, rise=best_rise, grasped_object=best_id)


def simulate_grasp(
    scene: Scene,
    T_world_grasp: npt.ArrayLike,
    width: float,
    mode: str = "arm",
    seed: int = 0,
    scene_dir: str | os.PathLike[str] | None = None,
    source: str = "auto",
    record: bool = True,
) -> GraspOutcome:
    """Build a world for ``scene``, run one grasp, close the world (for a worker process).

    Args:
        scene: the scene.
        T_world_grasp: (4, 4) grasp pose.
        width: grasp width, m.
        mode: "arm" or "floating".
        seed: the trial's seed.
        scene_dir: the scene folder (for object URDFs relative to it).
        source: "auto", "objects" or "cloud" (see ``build_world``).
        record: attach the SimTrace to the outcome.

    Raises:
        GraspLabError: the world cannot be built (missing or broken URDF).
    """
    with build_world(scene, scene_dir=scene_dir, source=source) as world:
        return execute_grasp(world, T_world_grasp, width, mode=mode, seed=seed, record=record)
