"""Run a suction or three-finger grasp in a World, and one entry point for every gripper kind.

``execute_candidate(world, kind, T_world_grasp, width, mode, seed)`` runs a
``two_finger`` grasp with ``sim.execute.execute_grasp`` (the Panda hand) and the
other kinds with the project's hands of ``sim.hands``, with the same protocol
(``ExecuteConfig``: pregrasp 10 cm back along the approach, straight approach,
grip, lift 15 cm, hold, success at a 10 cm rise), the same ``GraspOutcome``
reasons and a ``SimTrace`` when recorded.

Suction (seed 000 §3.3 in simulation): the cup approaches until it touches. The seal
holds only when (1) the approach is within ``seal_angle`` of the face normal, (2)
the face under the cup is flat within ``flatness`` and (3) the whole cup disc lies on
one object's face: nine rays along the approach through the cup disc (centre and
eight on the rim) must all hit the target, their mean normal within the angle (the
lip conforms to the facets of a collision mesh) and their hit points within the
flatness of their best-fit plane (``flatness_spread``).
Then a fixed constraint models the vacuum, its force bounded by
``vacuum_pressure x cup area``; a constraint loaded to its limit for
``break_steps`` steps breaks the seal (the object drops: ``slipped``). No seal is
``empty`` with the broken condition in the detail.

Three fingers: the open hand approaches, the underactuated fingers close until
contact (bounded torques), and at least two fingers must touch one object
(``empty`` otherwise) before the lift.

Both hands run floating (``sim.hands.SuctionCup`` / ``ThreeFingerHand`` on a fixed
constraint) or on the Panda arm (``sim.hands.MountedTool``: the tool in place of the Panda
hand, the arm following IK waypoints of the straight motions like ``execute_grasp``; the
cup is tried turned 0/90/180/270 deg and the three-finger hand 0/120/240 deg about the
approach, the same grasp, when the wrist cannot reach the first). Outcomes carry the
two-finger hand's fields (``phase``, ``touched``, ``height``, ``grasped_object``,
``dropped``) and a ``SimTrace`` whose robot reference names the hand
(``sim.hands.*_ROBOT_URDF``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from core.transforms import make_transform
from sim.execute import (
    ExecuteConfig,
    GraspOutcome,
    _contact_detail,
    _plan_arm,
    _smoothstep,
    _straight_line,
    _touched_names,
    _Trial,
    execute_grasp,
    object_name,
)
from sim.hands import MountedTool, SuctionCup, ThreeFingerHand
from sim.robot import pose_to_pybullet, pybullet_to_pose, within_reach
from sim.trace import SimTrace
from sim.world import World

KINDS = ("two_finger", "suction", "three_finger")
SEAL_RAYS_RIM = 8  # rays on the cup rim (plus one at the centre)
RAY_REACH = 0.03  # m, rays start and end this far either side of the cup lip
# Turns about the approach axis that leave each hand's grasp the same (tried in arm mode).
SYMMETRIES = {"suction": (0.0, 90.0, 180.0, 270.0), "three_finger": (0.0, 120.0, 240.0)}
Hand = SuctionCup | ThreeFingerHand | MountedTool


@dataclass(frozen=True)
class SuctionSimConfig:
    """The simulated seal.

    Attributes:
        cup_radius: m (the URDF's cup, GripperSpec.suction_radius).
        seal_angle: largest angle between the approach and the face normal, deg (ours).
        flatness: largest spread of the ray hit points about their best-fit plane over the
            cup disc, m (ours).
        vacuum_pressure: pressure difference the cup holds, Pa (ours: 60 kPa, a common
            ejector's vacuum); the force limit is this times the cup area (18.8 N).
        rim_share: rays on 95 % of the radius (just inside the lip).
        contact_window: the first touch must come within this of the grasp point along
            the approach, m (earlier is a collision).
        overshoot: the approach target lies this far beyond the grasp point, m (the cup presses on).
        break_steps: consecutive steps at the force limit that break the seal.
    """

    cup_radius: float = 0.010
    seal_angle: float = 20.0
    flatness: float = 0.002
    vacuum_pressure: float = 60_000.0
    rim_share: float = 0.95
    contact_window: float = 0.012
    overshoot: float = 0.004
    break_steps: int = 6

    def __post_init__(self) -> None:
        for name in ("cup_radius", "seal_angle", "flatness", "vacuum_pressure", "rim_share",
                     "contact_window", "overshoot"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SuctionSimConfig.{name}: expected a positive number, got {getattr(self, name)}")
        if self.break_steps < 1:
            raise ValueError(f"SuctionSimConfig.break_steps: expected >= 1, got {self.break_steps}")

    @property
    def force_limit(self) -> float:
        """The vacuum's holding force, N."""
        return self.vacuum_pressure * np.pi * self.cup_radius**2


class _Recorder:
    """Frames of a trial every ``every`` steps (the ``SimTrace`` of sim.trace)."""

    def __init__(self, world: World, hand: Hand, every: int):
        self.world, self.hand, self.every = world, hand, every
        self.steps: list[int] = []
        self.arm: list[np.ndarray] = []
        self.base: list[np.ndarray] = []
        self.fingers: list[np.ndarray] = []
        self.objects: list[np.ndarray] = []

    def capture(self, step: int, force: bool = False) -> None:
        if (not force and step % self.every) or (self.steps and self.steps[-1] == step):
            return
        self.steps.append(step)
        self.arm.append(self.hand.arm_joints())
        self.base.append(self.hand.base_pose())
        self.fingers.append(self.hand.finger_positions())
        self.objects.append(self.world.object_poses())

    def finish(self, T_world_grasp: np.ndarray, width: float, outcome: dict) -> SimTrace:
        objects = self.world.objects
        return SimTrace(
            mode=self.hand.mode, robot_urdf=self.hand.robot_urdf, dt=float(self.world.config.dt),
            frame_steps=np.array(self.steps, dtype=np.int64),
            arm_joints=np.array(self.arm, dtype=np.float64).reshape(-1, 7),
            fingers=np.array(self.fingers, dtype=np.float64).reshape(-1, 2),
            T_world_base=np.array(self.base, dtype=np.float64).reshape(-1, 4, 4),
            object_poses=np.array(self.objects, dtype=np.float64).reshape(-1, len(objects), 4, 4),
            object_ids=np.array([o.id for o in objects], dtype=np.int64),
            object_urdfs=tuple(o.urdf for o in objects),
            object_scales=np.array([o.scale for o in objects], dtype=np.float64),
            hull_vertices=tuple(np.zeros((0, 3)) if o.hull_vertices is None else o.hull_vertices for o in objects),
            hull_faces=tuple(np.zeros((0, 3), dtype=np.int64) if o.hull_faces is None else o.hull_faces
                             for o in objects),
            T_world_grasp=np.asarray(T_world_grasp, dtype=np.float64), width=float(width),
            scene_name=self.world.scene.name, outcome=dict(outcome),
        )


class _HandTrial(_Trial):
    """One trial of a project hand, floating or on the arm: plans the motions, moves, reports outcomes.

    ``plan`` fixes the three poses (pregrasp, the approach's end, the lift's end) and, on
    the arm, their IK waypoints; ``approach`` and ``lift`` then run them, and ``finish``
    makes the outcome (with the trace when recorded) like ``execute_grasp``'s.
    """

    def __init__(self, world: World, hand: Hand, T_world_grasp: np.ndarray, width: float,
                 config: ExecuteConfig, record: bool, seed: int):
        super().__init__(world, hand, config, False)  # type: ignore[arg-type]
        self.hand = hand
        self.T_world_grasp, self.width = T_world_grasp, width
        self.rng = np.random.default_rng(seed)
        every = max(1, round(1.0 / (config.frame_hz * world.config.dt)))
        self.recorder = _Recorder(world, hand, every) if record else None  # type: ignore[assignment]
        self.target = world.object_under(T_world_grasp[:3, 3])
        self.heights_before = world.object_heights()
        self.object_bodies = {obj.body: obj.id for obj in world.objects}
        self.approach_path: list[np.ndarray] = []
        self.lift_path: list[np.ndarray] = []
        self.on_step: Callable[[], None] | None = None  # called after each step (the seal's watch)

    def step(self) -> None:
        super().step()
        if self.on_step is not None:
            self.on_step()

    # ------------------------------------------------------------------ planning and motion
    def plan(self, T_approach_end: np.ndarray, T_lift: np.ndarray) -> str:
        """Fix the motions: pregrasp -> ``T_approach_end`` -> ``T_lift`` (grasp frames); "" or why not.

        Floating: each pose within the Panda's reach. Arm: IK waypoints along both straight
        lines, for the grasp or one of its symmetric turns about the approach.
        """
        config, hand = self.config, self.hand
        T_pregrasp = self.T_world_grasp @ make_transform(t=[0.0, 0.0, -config.pregrasp_distance])
        if not isinstance(hand, MountedTool):
            self.poses = [T @ hand.T_grasp_hand for T in (T_pregrasp, T_approach_end, T_lift)]
            if not all(within_reach(self.world.scene.T_world_robot, T) for T in self.poses):
                return "outside the Panda's reach from T_world_robot"
            return ""
        hand.unpark()
        for degrees in SYMMETRIES[hand.kind]:
            turn = make_transform(Rotation.from_euler("z", degrees, degrees=True).as_matrix())
            approach = _straight_line(T_pregrasp @ turn, T_approach_end @ turn, config.waypoint_spacing)
            lift = _straight_line(T_approach_end @ turn, T_lift @ turn, config.waypoint_spacing)
            path = _plan_arm(hand, [T @ hand.T_grasp_hand for T in approach + lift[1:]], self.rng)
            if path is not None:
                self.approach_path, self.lift_path = path[: len(approach)], path[len(approach) - 1:]
                return ""
        return "no IK solution within 5 mm / 3 deg"

    def place(self) -> None:
        """The hand at the pregrasp, at rest."""
        if isinstance(self.hand, MountedTool):
            self.hand.set_arm(self.approach_path[0])
        else:
            self.hand.teleport(self.poses[0])

    def approach(self) -> dict[int, set[int]]:
        """Pregrasp -> the approach's end, stopping on the first contact (returned)."""
        if isinstance(self.hand, MountedTool):
            return self.move_arm(self.approach_path, self.config.approach_steps, stop_on_contact=True)
        return self.move_straight(self.poses[0], self.poses[1], self.config.approach_steps, True)

    def lift(self) -> None:
        """From where the hand is to the lift's end (no contact stop)."""
        hand = self.hand
        if isinstance(hand, MountedTool):
            self.move_arm([hand.arm_joints(), *self.lift_path[1:]], self.config.lift_steps, stop_on_contact=False)
        else:
            self.move_straight(hand.T_world_hand(), self.poses[2], self.config.lift_steps, False)

    def move_straight(self, T_from: np.ndarray, T_to: np.ndarray, steps: int,
                      stop_on_contact: bool) -> dict[int, set[int]]:
        """Straight flange motion of a floating hand; the contacts when it stopped on one."""
        assert not isinstance(self.hand, MountedTool)
        for k in range(1, steps + 1):
            T = T_to.copy()
            s = _smoothstep(k / steps)
            T[:3, 3] = (1.0 - s) * T_from[:3, 3] + s * T_to[:3, 3]
            self.hand.command_hand(T)
            self.step()
            if stop_on_contact:
                touching = self.robot_contacts()
                if touching:
                    return touching
        return {}

    # ------------------------------------------------------------------ outcomes
    def finish(self, reason: str, phase: str, lifted: int | None = None, rise: float = 0.0, detail: str = "",
               **extra) -> GraspOutcome:
        outcome = GraspOutcome(success=reason == "success", reason=reason, mode=self.hand.mode,
                               target_object=self.target, lifted_object=lifted, rise=rise, steps=self.steps,
                               detail=detail, phase=phase, **extra)
        if self.recorder is None:
            return outcome
        self.capture(force=True)
        trace = self.recorder.finish(self.T_world_grasp, self.width, outcome.to_dict())
        return GraspOutcome(**{**outcome.__dict__, "trace": trace})

    def collided(self, touching: dict[int, set[int]], phase: str) -> GraspOutcome:
        """A ``collision`` outcome with what touched what, how far above the grasp pose."""
        height = float((self.T_world_grasp[:3, 3] - self.hand.T_world_tcp()[:3, 3]) @ self.T_world_grasp[:3, 2])
        return self.finish("collision", phase, detail=_contact_detail(self.world, self.hand, touching, phase, height),
                           touched=_touched_names(self.world, touching), height=height)

    def held_result(self, held_bodies: set[int], grasped: int | None) -> GraspOutcome:
        """The outcome after the hold, from the bodies still held (``grasped``: the body gripped)."""
        rise = self.world.object_heights() - self.heights_before
        grasped_id = self.object_bodies.get(grasped) if grasped is not None else None
        candidates = [(float(rise[i]), obj.id) for i, obj in enumerate(self.world.objects) if obj.body in held_bodies]
        if not candidates:
            grasped_rise = float(rise[[o.id for o in self.world.objects].index(grasped_id)]) \
                if grasped_id is not None else 0.0
            name = object_name(grasped_id) if grasped_id is not None else "the object"
            return self.finish("slipped", "lift", rise=grasped_rise, grasped_object=grasped_id, dropped=True,
                               detail=f"{name} left the hand during the lift (rose {grasped_rise:.3f} m)")
        best_rise, best_id = max(candidates)
        if best_rise < self.config.success_rise:
            return self.finish("slipped", "lift", rise=best_rise, grasped_object=best_id,
                               detail=f"{object_name(best_id)} rose only {best_rise:.3f} m "
                                      f"(needs {self.config.success_rise:.3f} m)")
        if self.target is not None and best_id != self.target:
            return self.finish("wrong_object", "lift", lifted=best_id, rise=best_rise, grasped_object=best_id,
                               detail=f"lifted {object_name(best_id)}, aimed at {object_name(self.target)}")
        return self.finish("success", "lift", lifted=best_id, rise=best_rise, grasped_object=best_id)


def _prepare(world: World, kind: str, T_world_grasp: np.ndarray, width: float, config: ExecuteConfig,
             mode: str, friction_scale: float, record: bool, seed: int) -> _HandTrial:
    world.begin_trial("floating", friction_scale)  # restores the initial state (and parks the Panda)
    hand: Hand
    if mode == "arm":
        hand = MountedTool(world.client, world.robot_config, world.scene.T_world_robot, kind)
    else:
        hand = SuctionCup(world.client) if kind == "suction" else ThreeFingerHand(world.client)
    for link in hand.finger_links:
        world.client.changeDynamics(hand.body, link, lateralFriction=1.0 * friction_scale)
    return _HandTrial(world, hand, T_world_grasp, width, config, record, seed)


def seal_check(world: World, T_world_grasp: np.ndarray, target_body: int | None,
               config: SuctionSimConfig) -> str:
    """"" when the cup would seal at the grasp pose, else which condition breaks.

    Rays along the approach through the cup disc (centre + ``SEAL_RAYS_RIM`` on the rim)
    must all hit ``target_body``, with their mean normal within ``seal_angle`` of the
    approach's reverse and hit points within ``flatness`` of their best-fit plane.
    """
    angles = np.linspace(0.0, 2 * np.pi, SEAL_RAYS_RIM, endpoint=False)
    rim = config.rim_share * config.cup_radius
    local = np.vstack([[0.0, 0.0], np.column_stack([rim * np.cos(angles), rim * np.sin(angles)])])
    R, origin = T_world_grasp[:3, :3], T_world_grasp[:3, 3]
    starts = origin + (np.column_stack([local, np.full(len(local), -RAY_REACH)]) @ R.T)
    ends = origin + (np.column_stack([local, np.full(len(local), RAY_REACH)]) @ R.T)
    hits = world.client.rayTestBatch(starts.tolist(), ends.tolist())
    bodies = [h[0] for h in hits]
    if any(b < 0 for b in bodies) or (target_body is not None and any(b != target_body for b in bodies)) \
            or len(set(bodies)) != 1:
        return "cup disc not on one face"
    normals = np.array([h[4] for h in hits])
    mean_normal = normals.sum(axis=0) / max(float(np.linalg.norm(normals.sum(axis=0))), 1e-12)
    approach = R[:, 2]
    # the cup's lip conforms to the face: the approach is judged against the mean normal under
    # the disc (a collision mesh's facets tilt from ray to ray)
    angle = float(np.degrees(np.arccos(np.clip(-(mean_normal @ approach), -1.0, 1.0))))
    if angle > config.seal_angle:
        return f"approach {angle:.0f} deg off the face normal (limit {config.seal_angle:g})"
    spread = flatness_spread(np.array([h[3] for h in hits]))
    if spread > config.flatness:
        return f"face not flat under the cup ({1000 * spread:.1f} mm)"
    return ""


def flatness_spread(points: npt.NDArray[np.float64]) -> float:
    """How far (N, 3) points stray from their best-fit plane: max - min of the signed distances, m.

    A flat face gives 0 at any tilt of the approach (the depth spread along a tilted approach
    does not: a disc of radius r over a flat face tilted by a reads 2 r tan a).
    """
    centred = points - points.mean(axis=0)
    normal = np.linalg.svd(centred, full_matrices=False)[2][-1]
    distance = centred @ normal
    return float(distance.max() - distance.min())


def execute_suction(world: World, T_world_grasp: npt.ArrayLike, seed: int = 0, config: ExecuteConfig | None = None,
                    suction: SuctionSimConfig | None = None, friction_scale: float = 1.0,
                    record: bool = False, mode: str = "floating") -> GraspOutcome:
    """One suction trial, floating or on the arm (see the module docstring); ``seed`` seeds the IK restarts."""
    config, suction = config or ExecuteConfig(), suction or SuctionSimConfig()
    T_world_grasp = np.asarray(T_world_grasp, dtype=np.float64)
    trial = _prepare(world, "suction", T_world_grasp, 2 * suction.cup_radius, config, mode, friction_scale,
                     record, seed)
    hand, client = trial.hand, world.client
    T_end = T_world_grasp @ make_transform(t=[0.0, 0.0, suction.overshoot])
    T_lift = make_transform(t=[0.0, 0.0, config.lift_height]) @ T_end
    why = trial.plan(T_end, T_lift)
    if why:
        return trial.finish("unreachable", "plan", detail=why)
    trial.place()
    trial.capture(force=True)
    client.performCollisionDetection()
    touching = trial.robot_contacts()
    if touching:
        return trial.collided(touching, "pregrasp")
    target_body = next((o.body for o in world.objects if o.id == trial.target), None)
    broken = seal_check(world, T_world_grasp, target_body, suction)
    touching = trial.approach()
    if not touching:
        return trial.finish("empty", "approach", detail="the cup reached the grasp pose touching nothing")
    short = float(np.dot(T_world_grasp[:3, 3] - hand.T_world_tcp()[:3, 3], T_world_grasp[:3, 2]))
    objects = set(touching) & set(trial.object_bodies)
    by_tool = all(links <= {hand.tool_link} for links in touching.values())
    if short > suction.contact_window or not objects or not by_tool:
        return trial.collided(touching, "approach")
    if broken:
        return trial.finish("empty", "close", detail=f"no seal: {broken}")
    body = target_body if target_body in objects else min(objects)
    T_world_tool_com = hand.T_world_hand() @ hand.T_tool_com()
    position, quat = client.getBasePositionAndOrientation(body)
    T_cup_object = np.linalg.inv(T_world_tool_com) @ pybullet_to_pose(position, quat)
    child_position, child_quat = pose_to_pybullet(np.linalg.inv(T_cup_object))
    seal = client.createConstraint(hand.body, hand.tool_link, body, -1, client.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                   child_position, childFrameOrientation=child_quat)
    client.changeConstraint(seal, maxForce=suction.force_limit)
    state = {"at_limit": 0, "sealed": True}

    def watch_seal() -> None:
        if not state["sealed"]:
            return
        force = float(np.linalg.norm(client.getConstraintState(seal)[:3]))
        state["at_limit"] = state["at_limit"] + 1 if force >= 0.98 * suction.force_limit else 0
        if state["at_limit"] >= suction.break_steps:
            client.removeConstraint(seal)
            state["sealed"] = False

    trial.on_step = watch_seal
    trial.lift()
    trial.settle(config.hold_steps)
    trial.on_step = None
    if not state["sealed"]:
        trial.settle(config.settle_steps)
        rise = trial.world.object_heights() - trial.heights_before
        grasped = trial.object_bodies[body]
        grasped_rise = float(rise[[o.id for o in world.objects].index(grasped)])
        return trial.finish("slipped", "lift", rise=grasped_rise, grasped_object=grasped, dropped=True,
                            detail=f"seal broke: the load reached the {suction.force_limit:.1f} N vacuum limit")
    return trial.held_result({body}, body)


def execute_three_finger(world: World, T_world_grasp: npt.ArrayLike, width: float, seed: int = 0,
                         config: ExecuteConfig | None = None, friction_scale: float = 1.0,
                         record: bool = False, mode: str = "floating") -> GraspOutcome:
    """One three-finger trial, floating or on the arm (see the module docstring); ``seed`` seeds the IK restarts."""
    config = config or ExecuteConfig()
    T_world_grasp = np.asarray(T_world_grasp, dtype=np.float64)
    trial = _prepare(world, "three_finger", T_world_grasp, width, config, mode, friction_scale, record, seed)
    hand = trial.hand
    assert isinstance(hand, (ThreeFingerHand, MountedTool))
    T_lift = make_transform(t=[0.0, 0.0, config.lift_height]) @ T_world_grasp
    why = trial.plan(T_world_grasp, T_lift)
    if why:
        return trial.finish("unreachable", "plan", detail=why)
    trial.place()
    hand.set_open()
    trial.capture(force=True)
    world.client.performCollisionDetection()
    touching = trial.robot_contacts()
    if touching:
        return trial.collided(touching, "pregrasp")
    touching = trial.approach()
    if touching:
        return trial.collided(touching, "approach")
    trial.settle(config.settle_steps)
    hand.close()
    trial.settle(2 * config.close_steps)
    gripped = {b: hand.fingers_touching(b) for b in trial.object_bodies}
    best = max(gripped, key=lambda b: (gripped[b], -b), default=None)
    if best is None or gripped[best] < 2:
        return trial.finish("empty", "close", detail="fewer than two fingers on any object")
    trial.lift()
    trial.settle(config.hold_steps)
    held = {b for b in trial.object_bodies if hand.fingers_touching(b) >= 1}
    return trial.held_result(held, best)


def execute_candidate(world: World, kind: str, T_world_grasp: npt.ArrayLike, width: float, mode: str = "floating",
                      seed: int = 0, config: ExecuteConfig | None = None, friction_scale: float = 1.0,
                      record: bool = False) -> GraspOutcome:
    """Run one grasp of any gripper kind (see the module docstring).

    Args:
        world: the World.
        kind: ``two_finger`` (the Panda hand, ``sim.execute.execute_grasp``), ``suction`` or ``three_finger``.
        T_world_grasp: (4, 4) grasp pose (FORMATS.md frame of the kind).
        width: grasp width, m (two fingers: the opening; three fingers: the contact circle's diameter).
        mode: "arm" or "floating".
        seed: the trial's seed (IK restarts).
        config: the protocol.
        friction_scale: multiplies the objects' and fingers' friction.
        record: attach a SimTrace.

    Raises:
        ValueError: an unknown kind or mode.
    """
    if kind == "two_finger":
        return execute_grasp(world, T_world_grasp, width, mode=mode, seed=seed, config=config,
                             friction_scale=friction_scale, record=record)
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if mode not in ("arm", "floating"):
        raise ValueError(f"mode: expected 'arm' or 'floating', got {mode!r}")
    if kind == "suction":
        return execute_suction(world, T_world_grasp, seed, config, friction_scale=friction_scale, record=record,
                               mode=mode)
    return execute_three_finger(world, T_world_grasp, width, seed, config, friction_scale, record, mode=mode)


def simulate_candidate(scene, kind: str, T_world_grasp: npt.ArrayLike, width: float, mode: str = "floating",
                       seed: int = 0, scene_dir=None, source: str = "auto", record: bool = True) -> GraspOutcome:
    """``sim.execute.simulate_grasp`` for any gripper kind: build the scene's world, run the grasp on
    its kind's hand (``execute_candidate``), close the world (for a worker process)."""
    from sim.world import build_world

    with build_world(scene, scene_dir=scene_dir, source=source) as world:
        return execute_candidate(world, kind, T_world_grasp, width, mode=mode, seed=seed, record=record)
