"""The project's suction cup and three-finger hand in pybullet: floating, or on the Panda arm.

Both URDFs live in ``sim/assets`` (made by the project, primitives only). Floating, like
the floating Panda hand (``sim.robot.FloatingHand``), each body is held and moved by a
fixed constraint to the world with a bounded force. On the arm (``MountedTool``), the
tool replaces the Panda hand: ``mounted_urdf_path`` cuts ``panda.urdf`` at the flange
(``panda_link8``) and fixes the tool's root link there with the Panda hand's own mount
(``panda_hand_joint``: -45 deg about z), so the tool's frame takes the place of the
``panda_hand`` frame. Their frames: the flange face at the origin, +z the approach;
``T_hand_grasp`` places the grasp frame (FORMATS.md: the cup's contact point, or the
centre of the three contacts).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core.transforms import make_transform
from sim.robot import (
    PandaArm,
    RobotConfig,
    panda_urdf_part,
    pose_to_pybullet,
    pybullet_to_pose,
    write_temp_urdf,
)

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

ASSETS = Path(__file__).resolve().parent / "assets"
SUCTION_URDF = ASSETS / "suction_cup.urdf"
THREE_FINGER_URDF = ASSETS / "three_finger_hand.urdf"
# Trace references (SimTrace.robot_urdf) of the two hands: a path inside the grasplab package.
SUCTION_ROBOT_URDF = "grasplab:sim/assets/suction_cup.urdf"
THREE_FINGER_ROBOT_URDF = "grasplab:sim/assets/three_finger_hand.urdf"
# ... and of the two mounted on the Panda arm (a URDF written by ``mounted_urdf_path``).
ARM_SUCTION_ROBOT_URDF = "grasplab:arm/suction_cup"
ARM_THREE_FINGER_ROBOT_URDF = "grasplab:arm/three_finger_hand"
TOOL_URDFS = {"suction": SUCTION_URDF, "three_finger": THREE_FINGER_URDF}
TOOL_ROOTS = {"suction": "cup", "three_finger": "palm"}  # each URDF's root link
MOUNT_LINK = "panda_link8"  # the Panda's flange
MOUNT_RPY = "0 0 -0.785398163397"  # panda.urdf's panda_hand_joint

CUP_TCP = 0.085  # m, flange face to the cup lip (suction_cup.urdf)
THREE_FINGER_TCP = 0.095  # m, flange face to the contacts' centre (three_finger_hand.urdf)
FINGER_OPEN = -0.35  # rad, proximal joints when open (tips ~66 mm from the axis)
FINGER_CLOSED = 1.4  # rad, the joints' upper limit (the closing target)
PROXIMAL_TORQUE = 2.0  # N·m, bounded closing torque of a proximal joint (ours)
DISTAL_TORQUE = 0.8  # N·m, the distal joint's: weaker, so it curls once the proximal is blocked (ours)
FINGER_SPEED = 2.0  # rad/s, closing speed (ours)
PARK_POSITION = (0.0, 0.0, -50.0)  # m, far below the world


def resolve_robot_urdf(reference: str) -> Path:
    """The file of a ``grasplab:`` robot reference (ValueError for anything else)."""
    mapping = {SUCTION_ROBOT_URDF: SUCTION_URDF, THREE_FINGER_ROBOT_URDF: THREE_FINGER_URDF}
    mounted = {ARM_SUCTION_ROBOT_URDF: "suction", ARM_THREE_FINGER_ROBOT_URDF: "three_finger"}
    if reference in mounted:
        return mounted_urdf_path(mounted[reference])
    if reference not in mapping:
        raise ValueError(f"robot_urdf {reference!r}: expected one of {sorted(mapping | mounted)}")
    return mapping[reference]


@functools.cache
def mounted_urdf_path(tool: str) -> Path:
    """A URDF of the Panda arm with the project's ``tool`` ("suction" or "three_finger") in
    place of the Panda hand: ``panda.urdf``'s links up to the flange (absolute mesh paths into
    ``pybullet_data``), the tool's links and joints, and a fixed ``tool_mount`` joint from the
    flange to the tool's root. Written once per process into the temp folder (content hash
    in the name), like ``sim.robot.hand_urdf_path``.
    """
    if tool not in TOOL_URDFS:
        raise ValueError(f"tool: expected one of {sorted(TOOL_URDFS)}, got {tool!r}")
    root = panda_urdf_part({f"panda_link{i}" for i in range(9)}, "child")
    names = {element.get("name") for element in root if element.tag == "material"}
    for element in ET.parse(TOOL_URDFS[tool]).getroot():
        if element.tag != "material" or element.get("name") not in names:
            root.append(element)
    mount = ET.SubElement(root, "joint", name="tool_mount", type="fixed")
    ET.SubElement(mount, "parent", link=MOUNT_LINK)
    ET.SubElement(mount, "child", link=TOOL_ROOTS[tool])
    ET.SubElement(mount, "origin", rpy=MOUNT_RPY, xyz="0 0 0")
    root.set("name", f"panda_arm_{TOOL_ROOTS[tool]}")
    return write_temp_urdf(root, f"grasplab_panda_{tool}")


def replay_configuration(mode: str, arm_joints: npt.NDArray[np.float64], fingers: npt.NDArray[np.float64],
                         n_actuated: int) -> npt.NDArray[np.float64]:
    """The actuated joint values of one trace frame of a project hand, in URDF order: the 7 arm
    joints on the arm, then the three-finger hand's (proximal, distal) pair on each finger
    (the cup has no joint)."""
    arm = np.asarray(arm_joints, dtype=np.float64) if mode == "arm" else np.zeros(0)
    return np.concatenate([arm, np.tile(np.asarray(fingers, dtype=np.float64), 3)])[:n_actuated]


class _Fingers:
    """The three-finger hand's underactuated fingers, on whichever body carries them.

    Each finger's proximal joint closes with a bounded torque; its distal joint closes
    with a weaker one, so a finger blocked at its proximal link keeps curling its
    distal link around the object (the underactuated behaviour, without a tendon).
    """

    client: BulletClient
    body: int

    def _init_fingers(self) -> None:
        client = self.client
        names = {client.getJointInfo(self.body, j)[1].decode(): j for j in range(client.getNumJoints(self.body))}
        self.proximal = tuple(names[f"finger{i}_proximal_joint"] for i in range(3))
        self.distal = tuple(names[f"finger{i}_distal_joint"] for i in range(3))
        self.finger_links = self.proximal + self.distal  # a joint's child link has the joint's index

    def set_open(self) -> None:
        """Teleport the fingers open and hold them there."""
        for j in self.proximal:
            self.client.resetJointState(self.body, j, FINGER_OPEN, 0.0)
        for j in self.distal:
            self.client.resetJointState(self.body, j, 0.0, 0.0)
        self._command(FINGER_OPEN, 0.0)

    def close(self) -> None:
        """Start closing every finger with the bounded torques."""
        self._command(FINGER_CLOSED, FINGER_CLOSED)

    def _command(self, proximal: float, distal: float) -> None:
        c = self.client
        c.setJointMotorControlArray(self.body, list(self.proximal), c.POSITION_CONTROL,
                                    targetPositions=[proximal] * 3, forces=[PROXIMAL_TORQUE] * 3,
                                    targetVelocities=[0.0] * 3)
        c.setJointMotorControlArray(self.body, list(self.distal), c.POSITION_CONTROL,
                                    targetPositions=[distal] * 3, forces=[DISTAL_TORQUE] * 3,
                                    targetVelocities=[0.0] * 3)
        for j in (*self.proximal, *self.distal):
            c.changeDynamics(self.body, j, maxJointVelocity=FINGER_SPEED)

    def joint_positions(self) -> npt.NDArray[np.float64]:
        """(3, 2) (proximal, distal) angle of each finger, rad."""
        return np.array([[self.client.getJointState(self.body, p)[0], self.client.getJointState(self.body, d)[0]]
                         for p, d in zip(self.proximal, self.distal, strict=True)])

    def finger_positions(self) -> npt.NDArray[np.float64]:
        """(2,) mean proximal and distal angles, rad (a trace's finger columns)."""
        return self.joint_positions().mean(axis=0)

    def fingers_touching(self, body: int) -> int:
        """How many of the three fingers (either link) touch ``body``."""
        touching = set()
        for contact in self.client.getContactPoints(bodyA=self.body, bodyB=body):
            link = contact[3]
            if link in self.proximal:
                touching.add(self.proximal.index(link))
            elif link in self.distal:
                touching.add(self.distal.index(link))
        return len(touching)


class _FloatingBody:
    """A URDF body held by a fixed constraint whose target is the flange pose."""

    mode = "floating"
    T_hand_grasp: npt.NDArray[np.float64]
    tool_link = -1  # the link that carries the cup or the palm
    finger_links: tuple[int, ...] = ()

    def __init__(self, client: BulletClient, urdf: Path, max_force: float) -> None:
        self.client = client
        self.max_force = max_force
        self.body = client.loadURDF(str(urdf), list(PARK_POSITION), [0, 0, 0, 1], useFixedBase=False)
        com_position, com_quat = client.getDynamicsInfo(self.body, -1)[3:5]
        self._T_link_com = pybullet_to_pose(com_position, com_quat)
        self.constraint = client.createConstraint(
            self.body, -1, -1, -1, client.JOINT_FIXED, [0.0, 0.0, 0.0],
            (-self._T_link_com[:3, :3].T @ self._T_link_com[:3, 3]).tolist(), list(PARK_POSITION),
            childFrameOrientation=[0.0, 0.0, 0.0, 1.0],
            parentFrameOrientation=pose_to_pybullet(np.linalg.inv(self._T_link_com))[1],
        )
        for link in (-1, *range(client.getNumJoints(self.body))):
            client.changeDynamics(self.body, link, activationState=client.ACTIVATION_STATE_DISABLE_SLEEPING)

    @property
    def T_grasp_hand(self) -> npt.NDArray[np.float64]:
        return np.linalg.inv(self.T_hand_grasp)

    def T_world_hand(self) -> npt.NDArray[np.float64]:
        """(4, 4) current flange pose."""
        position, quat = self.client.getBasePositionAndOrientation(self.body)
        return pybullet_to_pose(position, quat) @ np.linalg.inv(self._T_link_com)

    def T_world_tcp(self) -> npt.NDArray[np.float64]:
        """(4, 4) current grasp-frame pose."""
        return self.T_world_hand() @ self.T_hand_grasp

    def T_tool_com(self) -> npt.NDArray[np.float64]:
        """(4, 4) the tool link's centre-of-mass frame in the flange frame (a constraint's frame)."""
        return self._T_link_com

    def teleport(self, T_world_hand: npt.NDArray[np.float64]) -> None:
        """Put the flange at ``T_world_hand`` at rest and hold it there."""
        position, quat = pose_to_pybullet(T_world_hand @ self._T_link_com)
        self.client.resetBasePositionAndOrientation(self.body, position, quat)
        self.client.resetBaseVelocity(self.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.command_hand(T_world_hand)

    def command_hand(self, T_world_hand: npt.NDArray[np.float64]) -> None:
        """Drive the flange towards ``T_world_hand``."""
        position, quat = pose_to_pybullet(T_world_hand)
        self.client.changeConstraint(self.constraint, position, quat, maxForce=self.max_force)

    def robot_links(self) -> tuple[int, ...]:
        """Links whose contacts count as the hand touching something: all of them."""
        return (-1, *range(self.client.getNumJoints(self.body)))

    def base_pose(self) -> npt.NDArray[np.float64]:
        """(4, 4) the pose a replay places the URDF at: the flange."""
        return self.T_world_hand()

    def arm_joints(self) -> npt.NDArray[np.float64]:
        """(7,) NaN: floating, no arm."""
        return np.full(7, np.nan)


class SuctionCup(_FloatingBody):
    """The project's suction cup (``sim/assets/suction_cup.urdf``), floating."""

    T_hand_grasp = make_transform(t=[0.0, 0.0, CUP_TCP])
    robot_urdf = SUCTION_ROBOT_URDF
    kind = "suction"

    def __init__(self, client: BulletClient, max_force: float = 300.0) -> None:
        super().__init__(client, SUCTION_URDF, max_force)

    def finger_positions(self) -> npt.NDArray[np.float64]:
        """(2,) zeros: the cup has no fingers (the trace keeps its shape)."""
        return np.zeros(2)


class ThreeFingerHand(_Fingers, _FloatingBody):
    """The project's underactuated three-finger hand (``sim/assets/three_finger_hand.urdf``), floating."""

    T_hand_grasp = make_transform(t=[0.0, 0.0, THREE_FINGER_TCP])
    robot_urdf = THREE_FINGER_ROBOT_URDF
    kind = "three_finger"

    def __init__(self, client: BulletClient, max_force: float = 300.0) -> None:
        super().__init__(client, THREE_FINGER_URDF, max_force)
        self._init_fingers()


class MountedTool(_Fingers, PandaArm):
    """The Panda arm carrying the project's suction cup or three-finger hand (``mounted_urdf_path``).

    It is a ``PandaArm`` (fixed at ``T_world_robot``, joint position control, the same IK
    and parking) whose ``hand_link`` is the tool's root link: IK puts the tool's flange
    frame where the Panda hand's would go. The three-finger hand's fingers close as on the
    floating hand; the cup has no joints.
    """

    def __init__(self, client: BulletClient, config: RobotConfig, T_world_robot: npt.NDArray[np.float64],
                 tool: str) -> None:
        # PandaArm.__init__ loads panda.urdf with its hand; this loads the arm with the tool
        self.client, self.config, self.kind = client, config, tool
        self.T_world_robot = np.asarray(T_world_robot, dtype=np.float64)
        self.T_hand_grasp = make_transform(t=[0.0, 0.0, CUP_TCP if tool == "suction" else THREE_FINGER_TCP])
        self.robot_urdf = ARM_SUCTION_ROBOT_URDF if tool == "suction" else ARM_THREE_FINGER_ROBOT_URDF
        position, quat = pose_to_pybullet(self.T_world_robot)
        self.body = client.loadURDF(str(mounted_urdf_path(tool)), position, quat, useFixedBase=True,
                                    flags=client.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT)
        n = client.getNumJoints(self.body)
        links = {client.getJointInfo(self.body, j)[12].decode(): j for j in range(n)}
        self.hand_link = self.tool_link = links[TOOL_ROOTS[tool]]
        self.finger_joints = ()
        if tool == "three_finger":
            self._init_fingers()
        else:
            self.finger_links = ()
        com_position, com_quat = client.getDynamicsInfo(self.body, -1)[3:5]
        self._T_link_com = pybullet_to_pose(com_position, com_quat)
        tool_com = client.getDynamicsInfo(self.body, self.tool_link)[3:5]  # in the tool link's frame
        self._T_tool_com = pybullet_to_pose(*tool_com)
        for link in (-1, *range(n)):
            client.changeDynamics(self.body, link, activationState=client.ACTIVATION_STATE_DISABLE_SLEEPING)
        joints = {client.getJointInfo(self.body, j)[1].decode(): j for j in range(n)}
        self.arm_joint_ids = [joints[f"panda_joint{i}"] for i in range(1, 8)]
        infos = [client.getJointInfo(self.body, j) for j in self.arm_joint_ids]
        self.lower = np.array([info[8] for info in infos])
        self.upper = np.array([info[9] for info in infos])
        self.movable = [j for j in range(n) if client.getJointInfo(self.body, j)[2] != client.JOINT_FIXED]
        self.park()

    @property
    def T_grasp_hand(self) -> npt.NDArray[np.float64]:
        return np.linalg.inv(self.T_hand_grasp)

    def T_world_tcp(self) -> npt.NDArray[np.float64]:
        """(4, 4) current grasp-frame pose."""
        return self.T_world_hand() @ self.T_hand_grasp

    def T_tool_com(self) -> npt.NDArray[np.float64]:
        """(4, 4) the tool link's centre-of-mass frame in the flange frame (a constraint's frame)."""
        return self._T_tool_com

    def finger_positions(self) -> npt.NDArray[np.float64]:
        """(2,) the three-finger hand's mean (proximal, distal) angles, rad; zeros for the cup."""
        return _Fingers.finger_positions(self) if self.kind == "three_finger" else np.zeros(2)

    def set_friction(self, lateral_friction: float) -> None:
        """Set the fingers' lateral friction coefficient."""
        for link in self.finger_links:
            self.client.changeDynamics(self.body, link, lateralFriction=lateral_friction)
