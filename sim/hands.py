"""The project's suction cup and three-finger hand in pybullet, floating on a fixed constraint.

Both URDFs live in ``sim/assets`` (made by the project, primitives only). Like the
floating Panda hand (``sim.robot.FloatingHand``), each body is held and moved by a
fixed constraint to the world with a bounded force. Their frames: the flange face at
the origin, +z the approach; ``T_HAND_GRASP`` places the grasp frame (FORMATS.md: the
cup's contact point, or the centre of the three contacts).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core.transforms import make_transform
from sim.robot import pose_to_pybullet, pybullet_to_pose

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

ASSETS = Path(__file__).resolve().parent / "assets"
SUCTION_URDF = ASSETS / "suction_cup.urdf"
THREE_FINGER_URDF = ASSETS / "three_finger_hand.urdf"
# Trace references (SimTrace.robot_urdf) of the two hands: a path inside the grasplab package.
SUCTION_ROBOT_URDF = "grasplab:sim/assets/suction_cup.urdf"
THREE_FINGER_ROBOT_URDF = "grasplab:sim/assets/three_finger_hand.urdf"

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
    if reference not in mapping:
        raise ValueError(f"robot_urdf {reference!r}: expected one of {sorted(mapping)}")
    return mapping[reference]


class _FloatingBody:
    """A URDF body held by a fixed constraint whose target is the flange pose."""

    mode = "floating"
    T_hand_grasp: npt.NDArray[np.float64]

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

    def contacts(self) -> list[tuple]:
        """pybullet contact points of this body with anything else."""
        return [c for c in self.client.getContactPoints(bodyA=self.body) if c[2] != self.body]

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

    def __init__(self, client: BulletClient, max_force: float = 300.0) -> None:
        super().__init__(client, SUCTION_URDF, max_force)

    def finger_positions(self) -> npt.NDArray[np.float64]:
        """(2,) zeros: the cup has no fingers (the trace keeps its shape)."""
        return np.zeros(2)


class ThreeFingerHand(_FloatingBody):
    """The project's underactuated three-finger hand (``sim/assets/three_finger_hand.urdf``), floating.

    Each finger's proximal joint closes with a bounded torque; its distal joint closes
    with a weaker one, so a finger blocked at its proximal link keeps curling its
    distal link around the object (the underactuated behaviour, without a tendon).
    """

    T_hand_grasp = make_transform(t=[0.0, 0.0, THREE_FINGER_TCP])
    robot_urdf = THREE_FINGER_ROBOT_URDF

    def __init__(self, client: BulletClient, max_force: float = 300.0) -> None:
        super().__init__(client, THREE_FINGER_URDF, max_force)
        n = client.getNumJoints(self.body)
        names = {client.getJointInfo(self.body, j)[1].decode(): j for j in range(n)}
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
