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
lip conforms to the facets of a collision mesh) and their hit depths within the
flatness.
Then a fixed constraint models the vacuum, its force bounded by
``vacuum_pressure x cup area``; a constraint loaded to its limit for
``break_steps`` steps breaks the seal (the object drops: ``slipped``). No seal is
``empty`` with the broken condition in the detail.

Three fingers: the open hand approaches, the underactuated fingers close until
contact (bounded torques), and at least two fingers must touch one object
(``empty`` otherwise) before the lift.

Only floating mode is simulated for these two hands; arm mode is refused with a
ValueError (mounting them on the Panda arm is left for later).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.transforms import make_transform
from sim.execute import ExecuteConfig, GraspOutcome, _smoothstep, execute_grasp
from sim.hands import SuctionCup, ThreeFingerHand
from sim.robot import pose_to_pybullet, pybullet_to_pose, within_reach
from sim.trace import SimTrace
from sim.world import World

KINDS = ("two_finger", "suction", "three_finger")
SEAL_RAYS_RIM = 8  # rays on the cup rim (plus one at the centre)
RAY_REACH = 0.03  # m, rays start and end this far either side of the cup lip


@dataclass(frozen=True)
class SuctionSimConfig:
    """The simulated seal.

    Attributes:
        cup_radius: m (the URDF's cup, GripperSpec.suction_radius).
        seal_angle: largest angle between the approach and the face normal, deg (ours).
        flatness: largest spread of the ray hit depths over the cup disc, m (ours).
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

    def __init__(self, world: World, hand: SuctionCup | ThreeFingerHand, every: int, enabled: bool):
        self.world, self.hand, self.every, self.enabled = world, hand, every, enabled
        self.steps: list[int] = []
        self.base: list[np.ndarray] = []
        self.fingers: list[np.ndarray] = []
        self.objects: list[np.ndarray] = []

    def capture(self, step: int, force: bool = False) -> None:
        if not self.enabled or (not force and step % self.every) or (self.steps and self.steps[-1] == step):
            return
        self.steps.append(step)
        self.base.append(self.hand.base_pose())
        self.fingers.append(self.hand.finger_positions())
        self.objects.append(self.world.object_poses())

    def trace(self, T_world_grasp: np.ndarray, width: float, outcome: dict) -> SimTrace:
        objects = self.world.objects
        return SimTrace(
            mode="floating", robot_urdf=self.hand.robot_urdf, dt=float(self.world.config.dt),
            frame_steps=np.array(self.steps, dtype=np.int64), arm_joints=np.full((len(self.steps), 7), np.nan),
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


class _HandTrial:
    """Steps the world with one of the project's hands, records, reports outcomes."""

    def __init__(self, world: World, hand: SuctionCup | ThreeFingerHand, T_world_grasp: np.ndarray, width: float,
                 config: ExecuteConfig, record: bool):
        self.world, self.hand, self.config = world, hand, config
        self.T_world_grasp, self.width = T_world_grasp, width
        self.steps = 0
        every = max(1, round(1.0 / (config.frame_hz * world.config.dt)))
        self.recorder = _Recorder(world, hand, every, record)
        self.target = world.object_under(T_world_grasp[:3, 3])
        self.heights_before = world.object_heights()
        self.object_bodies = {obj.body: obj.id for obj in world.objects}

    def step(self) -> None:
        self.world.step()
        self.steps += 1
        self.recorder.capture(self.steps)

    def settle(self, steps: int) -> None:
        for _ in range(steps):
            self.step()

    def touching(self) -> set[int]:
        return {c[2] for c in self.hand.contacts() if c[8] <= self.config.contact_distance}

    def move(self, T_from: np.ndarray, T_to: np.ndarray, steps: int, stop_on_contact: bool) -> set[int]:
        """Straight flange motion; the bodies touched when it stopped on contact."""
        for k in range(1, steps + 1):
            T = T_to.copy()
            s = _smoothstep(k / steps)
            T[:3, 3] = (1.0 - s) * T_from[:3, 3] + s * T_to[:3, 3]
            self.hand.command_hand(T)
            self.step()
            if stop_on_contact:
                touching = self.touching()
                if touching:
                    return touching
        return set()

    def finish(self, reason: str, lifted: int | None = None, rise: float = 0.0, detail: str = "") -> GraspOutcome:
        outcome = GraspOutcome(success=reason == "success", reason=reason, mode="floating",
                               target_object=self.target, lifted_object=lifted, rise=rise, steps=self.steps,
                               detail=detail)
        if not self.recorder.enabled:
            return outcome
        self.recorder.capture(self.steps, force=True)
        trace = self.recorder.trace(self.T_world_grasp, self.width, outcome.to_dict())
        return GraspOutcome(**{**outcome.__dict__, "trace": trace})

    def held_result(self, held_bodies: set[int]) -> GraspOutcome:
        """The outcome after the hold, from the bodies still held."""
        rise = self.world.object_heights() - self.heights_before
        candidates = [(float(rise[i]), obj.id) for i, obj in enumerate(self.world.objects) if obj.body in held_bodies]
        if not candidates:
            return self.finish("slipped", detail="nothing held after the lift")
        best_rise, best_id = max(candidates)
        if best_rise < self.config.success_rise:
            return self.finish("slipped", rise=best_rise, detail=f"object {best_id} rose only {best_rise:.3f} m")
        if self.target is not None and best_id != self.target:
            return self.finish("wrong_object", lifted=best_id, rise=best_rise,
                               detail=f"lifted {best_id}, aimed at {self.target}")
        return self.finish("success", lifted=best_id, rise=best_rise)


def _prepare(world: World, kind: str, T_world_grasp: np.ndarray, width: float, config: ExecuteConfig,
             friction_scale: float, record: bool) -> tuple[_HandTrial, np.ndarray, np.ndarray, np.ndarray]:
    world.begin_trial("floating", friction_scale)  # restores the initial state (and parks the Panda)
    hand = SuctionCup(world.client) if kind == "suction" else ThreeFingerHand(world.client)
    if isinstance(hand, ThreeFingerHand):
        for link in hand.finger_links:
            world.client.changeDynamics(hand.body, link, lateralFriction=1.0 * friction_scale)
    trial = _HandTrial(world, hand, T_world_grasp, width, config, record)
    T_pregrasp = T_world_grasp @ make_transform(t=[0.0, 0.0, -config.pregrasp_distance])
    T_lift = make_transform(t=[0.0, 0.0, config.lift_height]) @ T_world_grasp
    return trial, T_pregrasp, T_lift, hand.T_grasp_hand


def seal_check(world: World, T_world_grasp: np.ndarray, target_body: int | None,
               config: SuctionSimConfig) -> str:
    """"" when the cup would seal at the grasp pose, else which condition breaks.

    Rays along the approach through the cup disc (centre + ``SEAL_RAYS_RIM`` on the rim)
    must all hit ``target_body``, with their mean normal within ``seal_angle`` of the
    approach's reverse and hit depths within ``flatness`` of each other.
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
    # the disc (a collision mesh's facets tilt from ray to ray); the depth spread checks flatness
    angle = float(np.degrees(np.arccos(np.clip(-(mean_normal @ approach), -1.0, 1.0))))
    if angle > config.seal_angle:
        return f"approach {angle:.0f} deg off the face normal (limit {config.seal_angle:g})"
    depths = np.array([h[2] for h in hits]) * 2 * RAY_REACH
    if float(depths.max() - depths.min()) > config.flatness:
        return f"face not flat under the cup ({1000 * (depths.max() - depths.min()):.1f} mm)"
    return ""


def execute_suction(world: World, T_world_grasp: npt.ArrayLike, seed: int = 0, config: ExecuteConfig | None = None,
                    suction: SuctionSimConfig | None = None, friction_scale: float = 1.0,
                    record: bool = False) -> GraspOutcome:
    """One floating suction trial (see the module docstring); ``seed`` is unused (physics is deterministic)."""
    del seed
    config, suction = config or ExecuteConfig(), suction or SuctionSimConfig()
    T_world_grasp = np.asarray(T_world_grasp, dtype=np.float64)
    trial, T_pregrasp, T_lift, T_grasp_hand = _prepare(world, "suction", T_world_grasp, 2 * suction.cup_radius,
                                                       config, friction_scale, record)
    hand, client = trial.hand, world.client
    if not all(within_reach(world.scene.T_world_robot, T @ T_grasp_hand) for T in (T_pregrasp, T_world_grasp, T_lift)):
        return trial.finish("unreachable", detail="outside the Panda's reach from T_world_robot")
    hand.teleport(T_pregrasp @ T_grasp_hand)
    trial.recorder.capture(0, force=True)
    client.performCollisionDetection()
    if trial.touching():
        return trial.finish("collision", detail=f"at the pregrasp, touching bodies {sorted(trial.touching())}")
    target_body = next((o.body for o in world.objects if o.id == trial.target), None)
    broken = seal_check(world, T_world_grasp, target_body, suction)
    T_end = T_world_grasp @ make_transform(t=[0.0, 0.0, suction.overshoot])
    touching = trial.move(T_pregrasp @ T_grasp_hand, T_end @ T_grasp_hand, config.approach_steps, True)
    if not touching:
        return trial.finish("empty", detail="the cup reached the grasp pose touching nothing")
    lip = (hand.T_world_hand() @ hand.T_hand_grasp)[:3, 3]
    short = float(np.dot(T_world_grasp[:3, 3] - lip, T_world_grasp[:3, 2]))
    objects = touching & set(trial.object_bodies)
    if short > suction.contact_window or not objects:
        return trial.finish("collision", detail=f"touched bodies {sorted(touching)} {short * 1000:.0f} mm before the grasp point")
    if broken:
        return trial.finish("empty", detail=f"no seal: {broken}")
    body = target_body if target_body in objects else min(objects)
    T_world_cup = hand.T_world_hand()
    position, quat = client.getBasePositionAndOrientation(body)
    T_cup_object = np.linalg.inv(T_world_cup @ hand._T_link_com) @ pybullet_to_pose(position, quat)
    child_position, child_quat = pose_to_pybullet(np.linalg.inv(T_cup_object))
    seal = client.createConstraint(hand.body, -1, body, -1, client.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                   child_position, childFrameOrientation=child_quat)
    client.changeConstraint(seal, maxForce=suction.force_limit)
    at_limit = 0
    sealed = True
    T_start = hand.T_world_hand()
    T_top = make_transform(t=[0.0, 0.0, config.lift_height]) @ T_start
    for k in range(1, config.lift_steps + config.hold_steps + 1):
        if k <= config.lift_steps:
            T = T_top.copy()
            s = _smoothstep(k / config.lift_steps)
            T[:3, 3] = (1 - s) * T_start[:3, 3] + s * T_top[:3, 3]
            hand.command_hand(T)
        trial.step()
        if sealed:
            force = float(np.linalg.norm(client.getConstraintState(seal)[:3]))
            at_limit = at_limit + 1 if force >= 0.98 * suction.force_limit else 0
            if at_limit >= suction.break_steps:
                client.removeConstraint(seal)
                sealed = False
    if not sealed:
        trial.settle(config.settle_steps)
        result = trial.held_result(set())
        return trial.finish("slipped", rise=result.rise,
                            detail=f"seal broke: the load reached the {suction.force_limit:.1f} N vacuum limit")
    return trial.held_result({body})


def execute_three_finger(world: World, T_world_grasp: npt.ArrayLike, width: float, seed: int = 0,
                         config: ExecuteConfig | None = None, friction_scale: float = 1.0,
                         record: bool = False) -> GraspOutcome:
    """One floating three-finger trial (see the module docstring); ``seed`` is unused."""
    del seed
    config = config or ExecuteConfig()
    T_world_grasp = np.asarray(T_world_grasp, dtype=np.float64)
    trial, T_pregrasp, T_lift, T_grasp_hand = _prepare(world, "three_finger", T_world_grasp, width, config,
                                                       friction_scale, record)
    hand = trial.hand
    assert isinstance(hand, ThreeFingerHand)
    if not all(within_reach(world.scene.T_world_robot, T @ T_grasp_hand) for T in (T_pregrasp, T_world_grasp, T_lift)):
        return trial.finish("unreachable", detail="outside the Panda's reach from T_world_robot")
    hand.teleport(T_pregrasp @ T_grasp_hand)
    hand.set_open()
    trial.recorder.capture(0, force=True)
    world.client.performCollisionDetection()
    if trial.touching():
        return trial.finish("collision", detail=f"at the pregrasp, touching bodies {sorted(trial.touching())}")
    touching = trial.move(T_pregrasp @ T_grasp_hand, T_world_grasp @ T_grasp_hand, config.approach_steps, True)
    if touching:
        return trial.finish("collision", detail=f"during the approach, touching bodies {sorted(touching)}")
    trial.settle(config.settle_steps)
    hand.close()
    trial.settle(2 * config.close_steps)
    gripped = {b for b in trial.object_bodies if hand.fingers_touching(b) >= 2}
    if not gripped:
        return trial.finish("empty", detail="fewer than two fingers on any object")
    trial.move(T_world_grasp @ T_grasp_hand, T_lift @ T_grasp_hand, config.lift_steps, False)
    trial.settle(config.hold_steps)
    held = {b for b in trial.object_bodies if hand.fingers_touching(b) >= 1}
    return trial.held_result(held)


def execute_candidate(world: World, kind: str, T_world_grasp: npt.ArrayLike, width: float, mode: str = "floating",
                      seed: int = 0, config: ExecuteConfig | None = None, friction_scale: float = 1.0,
                      record: bool = False) -> GraspOutcome:
    """Run one grasp of any gripper kind (see the module docstring).

    Args:
        world: the World.
        kind: ``two_finger`` (the Panda hand, ``sim.execute.execute_grasp``), ``suction`` or ``three_finger``.
        T_world_grasp: (4, 4) grasp pose (FORMATS.md frame of the kind).
        width: grasp width, m (two fingers: the opening; three fingers: the contact circle's diameter).
        mode: "arm" or "floating" (suction and three fingers: floating only).
        seed: the trial's seed.
        config: the protocol.
        friction_scale: multiplies the objects' and fingers' friction.
        record: attach a SimTrace.

    Raises:
        ValueError: an unknown kind, or arm mode for suction / three fingers.
    """
    if kind == "two_finger":
        return execute_grasp(world, T_world_grasp, width, mode=mode, seed=seed, config=config,
                             friction_scale=friction_scale, record=record)
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if mode != "floating":
        raise ValueError(f"mode: {kind} grasps run floating only (arm mode is not built yet), got {mode!r}")
    if kind == "suction":
        return execute_suction(world, T_world_grasp, seed, config, friction_scale=friction_scale, record=record)
    return execute_three_finger(world, T_world_grasp, width, seed, config, friction_scale, record)


def simulate_candidate(scene, kind: str, T_world_grasp: npt.ArrayLike, width: float, mode: str = "floating",
                       seed: int = 0, scene_dir=None, source: str = "auto", record: bool = True) -> GraspOutcome:
    """``sim.execute.simulate_grasp`` for any gripper kind: build the scene's world, run the grasp on
    its kind's hand (``execute_candidate``), close the world (for a worker process)."""
    from sim.world import build_world

    with build_world(scene, scene_dir=scene_dir, source=source) as world:
        return execute_candidate(world, kind, T_world_grasp, width, mode=mode, seed=seed, record=record)
