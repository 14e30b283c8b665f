"""The Franka Panda in pybullet: the full arm, or the hand alone moved by a constraint.

Both robots share one hand geometry (the ``panda_hand`` and finger links of
``pybullet_data/franka_panda/panda.urdf``) and one grasp-frame convention, so a
trial gives the same contacts whichever robot runs it.

Frames (FORMATS.md): the grasp frame has its origin midway between the fingertip
pads, +z the approach direction (palm towards object) and +y the closing
direction. The ``panda_hand`` link frame has the same axes — its fingers slide
along hand ±y and point along hand +z — with the fingertip centre
``TCP_OFFSET`` along hand z, so ``T_hand_grasp`` is a pure translation.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core.transforms import make_transform
from sim.bullet import pybullet_data_path

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

PANDA_URDF = "franka_panda/panda.urdf"
HAND_LINK = "panda_hand"
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
# Franka "F_T_EE": flange (= panda_hand origin here) to the fingertip centre, 0.1034 m
# along z (Franka Control Interface docs, default end effector).
TCP_OFFSET = 0.1034  # m
T_HAND_GRASP = make_transform(t=[0.0, 0.0, TCP_OFFSET])
T_GRASP_HAND = make_transform(t=[0.0, 0.0, -TCP_OFFSET])
FINGER_TRAVEL = 0.04  # m per finger (panda.urdf prismatic limit), so width 0-0.08 m
MAX_WIDTH = 2 * FINGER_TRAVEL  # m, the Panda hand's 0-80 mm (DESIGN.md GripperSpec)
# A ready pose above the table (the libfranka "home" configuration), rad.
HOME_JOINTS = (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398)
ARM_EFFORT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # N·m, panda.urdf joint limits
# Franka Panda datasheet: 855 mm maximum reach, measured from the shoulder (joint 2),
# which sits 0.333 m above the base (panda.urdf).
PANDA_REACH = 0.855  # m
SHOULDER_HEIGHT = 0.333  # m
IK_RESIDUAL = 1e-6  # m, pybullet IK stopping residual
PARK_OFFSET = (0.0, 0.0, -50.0)  # m: where an unused robot waits, far below the world


@dataclass(frozen=True)
class RobotConfig:
    """Control settings of the Panda in simulation.

    Attributes:
        finger_force: bounded closing force per finger, N (panda.urdf effort 20 N).
        hand_max_force: force of the floating hand's pose constraint, N (VGN uses 300 N).
        ik_pos_tol: reached-pose position tolerance of an IK solution, m (issue 8: 5 mm).
        ik_rot_tol: reached-pose angle tolerance, rad (issue 8: 3°).
        ik_iterations: pybullet IK iterations per call.
        ik_refinements: IK calls, each warm-started from the last solution.
        ik_restarts: extra seeded random starts tried when the home start fails.
        arm_position_gain: POSITION_CONTROL gain of the arm joints.
        max_joint_step: largest joint change between neighbouring waypoints of a
            straight motion (2 cm apart), rad; a bigger jump means IK switched branch.
    """

    finger_force: float = 20.0
    hand_max_force: float = 300.0
    ik_pos_tol: float = 0.005
    ik_rot_tol: float = float(np.deg2rad(3.0))
    ik_iterations: int = 200
    ik_refinements: int = 4
    ik_restarts: int = 4
    arm_position_gain: float = 0.3
    max_joint_step: float = 0.35

    def __post_init__(self) -> None:
        for name in (
            "finger_force", "hand_max_force", "ik_pos_tol", "ik_rot_tol", "arm_position_gain", "max_joint_step",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"RobotConfig.{name}: expected a positive number, got {getattr(self, name)}")
        for name in ("ik_iterations", "ik_refinements"):
            if getattr(self, name) < 1:
                raise ValueError(f"RobotConfig.{name}: expected at least 1, got {getattr(self, name)}")
        if self.ik_restarts < 0:
            raise ValueError(f"RobotConfig.ik_restarts: expected >= 0, got {self.ik_restarts}")


def within_reach(T_world_robot: npt.NDArray[np.float64], T_world_hand: npt.NDArray[np.float64]) -> bool:
    """True when the hand frame is within the Panda's reach sphere of its shoulder."""
    shoulder = T_world_robot[:3, :3] @ np.array([0.0, 0.0, SHOULDER_HEIGHT]) + T_world_robot[:3, 3]
    return bool(np.linalg.norm(T_world_hand[:3, 3] - shoulder) <= PANDA_REACH)


def pose_to_pybullet(T: npt.NDArray[np.float64]) -> tuple[list[float], list[float]]:
    """(4, 4) transform -> (position (3,), quaternion xyzw (4,)) as pybullet wants them."""
    from scipy.spatial.transform import Rotation

    return T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist()


def pybullet_to_pose(position: npt.ArrayLike, quat_xyzw: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """pybullet (position (3,), quaternion xyzw (4,)) -> (4, 4) transform."""
    from scipy.spatial.transform import Rotation

    return make_transform(Rotation.from_quat(np.asarray(quat_xyzw, dtype=np.float64)).as_matrix(), position)


def pose_error(T_a: npt.NDArray[np.float64], T_b: npt.NDArray[np.float64]) -> tuple[float, float]:
    """Position error (m) and rotation angle (rad) between two (4, 4) poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    R = T_a[:3, :3].T @ T_b[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
    return dp, angle


def panda_urdf_part(keep_links: set[str], joint_end: str) -> ET.Element:
    """``panda.urdf``'s links in ``keep_links`` and the joints whose ``joint_end`` ("parent" or
    "child") link is one of them, with absolute mesh paths into ``pybullet_data``."""
    data = Path(pybullet_data_path())
    root = ET.parse(data / PANDA_URDF).getroot()
    for element in list(root):
        if element.tag == "link" and element.get("name") not in keep_links:
            root.remove(element)
        elif element.tag == "joint":
            end = element.find(joint_end)
            if end is None or end.get("link") not in keep_links:
                root.remove(element)
    for mesh in root.iter("mesh"):
        relative = mesh.get("filename", "").removeprefix("package://")
        mesh.set("filename", str((data / "franka_panda" / relative).resolve()))
    return root


def write_temp_urdf(root: ET.Element, stem: str) -> Path:
    """``root`` written once into the temp folder as ``<stem>_<content hash>.urdf`` (atomically,
    so processes that race write the same file); its path."""
    text = ET.tostring(root, encoding="unicode")
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"{stem}_{digest}.urdf"
    if not path.is_file():
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(text)
        os.replace(partial, path)
    return path


@functools.cache
def hand_urdf_path() -> Path:
    """A URDF of the Panda hand alone, cut from ``panda.urdf`` (same links, meshes, joints).

    The file is written once per process into the temp folder, with absolute mesh
    paths into ``pybullet_data``; its name carries a hash of its content.
    """
    root = panda_urdf_part({HAND_LINK, "panda_leftfinger", "panda_rightfinger", "panda_grasptarget"}, "parent")
    root.set("name", "panda_hand")
    return write_temp_urdf(root, "grasplab_panda_hand")


def _joint_index(client: BulletClient, body: int) -> dict[str, int]:
    return {
        client.getJointInfo(body, j)[1].decode(): j for j in range(client.getNumJoints(body))
    }


def _link_index(client: BulletClient, body: int) -> dict[str, int]:
    links = {client.getBodyInfo(body)[0].decode(): -1}
    for j in range(client.getNumJoints(body)):
        links[client.getJointInfo(body, j)[12].decode()] = j
    return links


class _PandaBase:
    """What the arm and the floating hand share: fingers, hand pose, contacts."""

    mode: str
    body: int
    hand_link: int
    finger_joints: tuple[int, int]
    finger_links: tuple[int, int]

    def __init__(self, client: BulletClient, config: RobotConfig) -> None:
        self.client = client
        self.config = config

    def T_world_hand(self) -> npt.NDArray[np.float64]:
        """(4, 4) current pose of the ``panda_hand`` link frame."""
        if self.hand_link == -1:
            position, quat = self.client.getBasePositionAndOrientation(self.body)
            T_world_com = pybullet_to_pose(position, quat)
            return T_world_com @ np.linalg.inv(self._T_link_com)
        state = self.client.getLinkState(self.body, self.hand_link, computeForwardKinematics=True)
        return pybullet_to_pose(state[4], state[5])

    def T_world_tcp(self) -> npt.NDArray[np.float64]:
        """(4, 4) current grasp-frame pose (fingertip centre) of the hand."""
        return self.T_world_hand() @ T_HAND_GRASP

    def finger_positions(self) -> npt.NDArray[np.float64]:
        """(2,) finger joint positions, m (each finger's distance from the centre)."""
        return np.array([self.client.getJointState(self.body, j)[0] for j in self.finger_joints])

    def opening(self) -> float:
        """Current finger opening (width between the pads), m."""
        return float(self.finger_positions().sum())

    def set_fingers(self, width: float) -> None:
        """Teleport the fingers to an opening of ``width`` m (clipped to the hand's range)."""
        q = float(np.clip(width / 2.0, 0.0, FINGER_TRAVEL))
        for j in self.finger_joints:
            self.client.resetJointState(self.body, j, q, 0.0)
        self.command_fingers(width)

    def command_fingers(self, width: float) -> None:
        """Drive both fingers towards an opening of ``width`` m with the bounded force."""
        q = float(np.clip(width / 2.0, 0.0, FINGER_TRAVEL))
        self.client.setJointMotorControlArray(
            self.body,
            list(self.finger_joints),
            self.client.POSITION_CONTROL,
            targetPositions=[q, q],
            forces=[self.config.finger_force] * 2,
        )

    def robot_links(self) -> tuple[int, ...]:
        """Links whose contacts count as the robot touching something."""
        raise NotImplementedError

    def contact_bodies(self, exclude: frozenset[int] = frozenset()) -> set[int]:
        """Bodies (other than this robot and ``exclude``) touching a checked robot link."""
        links = set(self.robot_links())
        touching = set()
        for contact in self.client.getContactPoints(bodyA=self.body):
            if contact[3] in links and contact[2] != self.body and contact[2] not in exclude:
                touching.add(contact[2])
        return touching

    def bodies_between_fingers(self) -> set[int]:
        """Bodies touched by both fingers at once."""
        left = {c[2] for c in self.client.getContactPoints(bodyA=self.body, linkIndexA=self.finger_links[0])}
        right = {c[2] for c in self.client.getContactPoints(bodyA=self.body, linkIndexA=self.finger_links[1])}
        return (left & right) - {self.body}

    def finger_bodies(self) -> set[int]:
        """Bodies touched by either finger."""
        touching = set()
        for link in self.finger_links:
            touching |= {c[2] for c in self.client.getContactPoints(bodyA=self.body, linkIndexA=link)}
        return touching - {self.body}

    def set_friction(self, lateral_friction: float) -> None:
        """Set the fingers' lateral friction coefficient."""
        for link in self.finger_links:
            self.client.changeDynamics(self.body, link, lateralFriction=lateral_friction)

    def _init_fingers(self) -> None:
        joints = _joint_index(self.client, self.body)
        self.finger_joints = (joints[FINGER_JOINTS[0]], joints[FINGER_JOINTS[1]])
        links = _link_index(self.client, self.body)
        self.finger_links = (links["panda_leftfinger"], links["panda_rightfinger"])
        self.hand_link = links[HAND_LINK]
        self.base_finger_friction = float(
            self.client.getDynamicsInfo(self.body, self.finger_links[0])[1]
        )
        com_position, com_quat = self.client.getDynamicsInfo(self.body, -1)[3:5]
        self._T_link_com = pybullet_to_pose(com_position, com_quat)
        for link in (-1, *range(self.client.getNumJoints(self.body))):  # see World: no sleeping
            self.client.changeDynamics(
                self.body, link, activationState=self.client.ACTIVATION_STATE_DISABLE_SLEEPING
            )

    def _reset_base(self, T_world_link: npt.NDArray[np.float64]) -> None:
        """Teleport the base link frame to ``T_world_link``, at rest."""
        position, quat = pose_to_pybullet(T_world_link @ self._T_link_com)
        self.client.resetBasePositionAndOrientation(self.body, position, quat)
        self.client.resetBaseVelocity(self.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])


class FloatingHand(_PandaBase):
    """The Panda hand alone, held and moved by a fixed constraint to the world."""

    mode = "floating"

    def __init__(self, client: BulletClient, config: RobotConfig) -> None:
        super().__init__(client, config)
        self.park_pose = make_transform(t=PARK_OFFSET)
        position, quat = pose_to_pybullet(self.park_pose)
        self.body = client.loadURDF(str(hand_urdf_path()), position, quat, useFixedBase=False)
        self._init_fingers()
        self.constraint = client.createConstraint(
            self.body,
            -1,
            -1,
            -1,
            client.JOINT_FIXED,
            [0.0, 0.0, 0.0],
            (-self._T_link_com[:3, :3].T @ self._T_link_com[:3, 3]).tolist(),
            position,
            childFrameOrientation=[0.0, 0.0, 0.0, 1.0],
            parentFrameOrientation=pose_to_pybullet(np.linalg.inv(self._T_link_com))[1],
        )
        self.park()

    def robot_links(self) -> tuple[int, ...]:
        return (-1, *self.finger_links)

    def _set_constraint(self, T_world_hand: npt.NDArray[np.float64]) -> None:
        position, quat = pose_to_pybullet(T_world_hand)
        self.client.changeConstraint(
            self.constraint, position, quat, maxForce=self.config.hand_max_force
        )

    def teleport(self, T_world_hand: npt.NDArray[np.float64]) -> None:
        """Put the hand link frame at ``T_world_hand`` at rest, and hold it there."""
        self._reset_base(T_world_hand)
        self._set_constraint(T_world_hand)

    def park(self) -> None:
        """Move the hand out of the world."""
        self.teleport(self.park_pose)

    def command_hand(self, T_world_hand: npt.NDArray[np.float64]) -> None:
        """Drive the hand towards ``T_world_hand`` (the constraint's target)."""
        self._set_constraint(T_world_hand)

    def base_pose(self) -> npt.NDArray[np.float64]:
        """(4, 4) the pose a replay needs to place this robot: the hand link frame."""
        return self.T_world_hand()

    def arm_joints(self) -> npt.NDArray[np.float64]:
        """(7,) arm joint angles: NaN, the floating hand has no arm."""
        return np.full(len(ARM_JOINTS), np.nan)


class PandaArm(_PandaBase):
    """The full Panda arm, fixed at ``T_world_robot``, driven by joint position control."""

    mode = "arm"

    def __init__(
        self, client: BulletClient, config: RobotConfig, T_world_robot: npt.NDArray[np.float64]
    ) -> None:
        super().__init__(client, config)
        self.T_world_robot = np.asarray(T_world_robot, dtype=np.float64)
        position, quat = pose_to_pybullet(self.T_world_robot)
        self.body = client.loadURDF(
            str(Path(pybullet_data_path()) / PANDA_URDF),
            position,
            quat,
            useFixedBase=True,
            flags=client.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
        )
        self._init_fingers()
        joints = _joint_index(client, self.body)
        self.arm_joint_ids = [joints[name] for name in ARM_JOINTS]
        infos = [client.getJointInfo(self.body, j) for j in self.arm_joint_ids]
        self.lower = np.array([info[8] for info in infos])
        self.upper = np.array([info[9] for info in infos])
        self.movable = [
            j for j in range(client.getNumJoints(self.body))
            if client.getJointInfo(self.body, j)[2] != client.JOINT_FIXED
        ]
        self.park()

    def robot_links(self) -> tuple[int, ...]:
        # Everything but the base (link0 stands on the table by design).
        return tuple(range(self.client.getNumJoints(self.body)))

    def park(self) -> None:
        """Move the arm out of the world (its base teleported far below)."""
        self._reset_base(make_transform(t=PARK_OFFSET) @ self.T_world_robot)
        self.set_arm(np.array(HOME_JOINTS))

    def unpark(self) -> None:
        """Put the arm back at ``T_world_robot``."""
        self._reset_base(self.T_world_robot)

    def set_arm(self, q: npt.NDArray[np.float64]) -> None:
        """Teleport the 7 arm joints to ``q`` (rad), at rest, and hold them there."""
        for j, value in zip(self.arm_joint_ids, q):
            self.client.resetJointState(self.body, j, float(value), 0.0)
        self.command_arm(q)

    def command_arm(self, q: npt.NDArray[np.float64]) -> None:
        """Drive the 7 arm joints towards ``q`` (rad) by position control."""
        self.client.setJointMotorControlArray(
            self.body,
            self.arm_joint_ids,
            self.client.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            forces=list(ARM_EFFORT),
            positionGains=[self.config.arm_position_gain] * len(self.arm_joint_ids),
        )

    def arm_joints(self) -> npt.NDArray[np.float64]:
        """(7,) current arm joint angles, rad."""
        return np.array([self.client.getJointState(self.body, j)[0] for j in self.arm_joint_ids])

    def base_pose(self) -> npt.NDArray[np.float64]:
        """(4, 4) the pose a replay needs to place this robot: the arm base."""
        return self.T_world_robot.copy()

    def solve_ik(
        self,
        T_world_hand: npt.NDArray[np.float64],
        q_start: npt.NDArray[np.float64],
        rng: np.random.Generator | None = None,
    ) -> npt.NDArray[np.float64] | None:
        """Arm joints (7,) that put the hand at ``T_world_hand``, or None when unreachable.

        A solution counts only if forward kinematics puts the hand within
        ``ik_pos_tol`` and ``ik_rot_tol`` of the target and inside the joint limits.
        The search starts at ``q_start``, then (with ``rng``) at ``ik_restarts``
        random configurations. The joint state is left as it was.
        """
        saved = self.arm_joints()
        # the movable joints past the arm (the fingers): their limits and current values
        extra = [j for j in self.movable if j not in self.arm_joint_ids]
        extra_info = [self.client.getJointInfo(self.body, j) for j in extra]
        extra_lower, extra_upper = [info[8] for info in extra_info], [info[9] for info in extra_info]
        fingers = [self.client.getJointState(self.body, j)[0] for j in extra]
        position, quat = pose_to_pybullet(T_world_hand)
        starts = [np.asarray(q_start, dtype=np.float64)]
        if rng is not None:
            starts += [rng.uniform(self.lower, self.upper) for _ in range(self.config.ik_restarts)]
        solution = None
        try:
            for start in starts:
                q = start
                for _ in range(self.config.ik_refinements):
                    self._reset_arm(q)
                    # Null-space IK wants limits for every movable joint (arm + the fingers).
                    full = self.client.calculateInverseKinematics(
                        self.body,
                        self.hand_link,
                        position,
                        quat,
                        lowerLimits=[*self.lower.tolist(), *extra_lower],
                        upperLimits=[*self.upper.tolist(), *extra_upper],
                        jointRanges=[*(self.upper - self.lower).tolist(),
                                     *(hi - lo for lo, hi in zip(extra_lower, extra_upper))],
                        restPoses=[*start.tolist(), *fingers],
                        maxNumIterations=self.config.ik_iterations,
                        residualThreshold=IK_RESIDUAL,
                    )
                    q = np.array(full[: len(self.arm_joint_ids)])
                self._reset_arm(q)
                dp, angle = pose_error(self.T_world_hand(), T_world_hand)
                inside = np.all(q >= self.lower - 1e-6) and np.all(q <= self.upper + 1e-6)
                if dp <= self.config.ik_pos_tol and angle <= self.config.ik_rot_tol and inside:
                    solution = q
                    break
        finally:
            self._reset_arm(saved)
            for j, value in zip(extra, fingers):
                self.client.resetJointState(self.body, j, float(value), 0.0)
        return solution

    def _reset_arm(self, q: npt.NDArray[np.float64]) -> None:
        for j, value in zip(self.arm_joint_ids, q):
            self.client.resetJointState(self.body, j, float(value), 0.0)
