"""Collision validation of GPA candidates (seed 000 §3: "simple collision detection").

Each candidate's gripper is a few boxes in the grasp frame (the cup and its stem; each
finger's path down to its contact); a candidate collides when more than
``CollisionConfig.max_points`` of the scene's non-table points fall inside them.
The own object counts too, beyond a margin from the contact (a finger meeting a lip
above its contact is as bad as meeting a neighbour).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.grasps import GripperSpec, Prefilter
from core.planners.gpa.candidate import Candidate
from core.planners.gpa.config import CollisionConfig

CLOSING_CLEARANCE = 0.01  # m: the sim opens each finger this far beyond its contact (ExecuteConfig 2 cm total)
THREE_FINGER_THICKNESS = 0.016  # m, the project hand's finger (sim/assets/three_finger_hand.urdf)
THREE_FINGER_WIDTH = 0.016  # m
CUP_STEM_RADIUS = 0.012  # m, the cup's flange (sim/assets/suction_cup.urdf)


def _inside_box(local: npt.NDArray[np.float64], lo: npt.ArrayLike, hi: npt.ArrayLike) -> int:
    return int(np.count_nonzero(np.all((local >= lo) & (local <= hi), axis=1)))


def _local(points: npt.NDArray[np.float64], T: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return (points - T[:3, 3]) @ T[:3, :3]


def colliding_points(
    candidate: Candidate, points: npt.NDArray[np.float64], two_finger: GripperSpec, cup_radius: float,
    config: CollisionConfig,
) -> int:
    """How many (P, 3) scene points fall inside the candidate's gripper volume."""
    T = candidate.T_world_grasp
    m, back = config.margin, config.approach_length
    if candidate.mode == "suction":
        local = _local(points, T)
        r = max(cup_radius, CUP_STEM_RADIUS) + m
        radial = np.hypot(local[:, 0], local[:, 1])
        return int(np.count_nonzero((radial <= r) & (local[:, 2] <= -config.surface_clearance) & (local[:, 2] >= -back)))
    if candidate.mode == "three_finger":
        total = 0
        centre = T[:3, 3]
        for contact in candidate.contacts:
            radial = contact - centre
            radial[2] = 0.0
            radial /= max(np.linalg.norm(radial), 1e-9)
            frame = np.eye(4)
            frame[:3, 0], frame[:3, 2] = radial, T[:3, 2]
            frame[:3, 1] = np.cross(frame[:3, 2], frame[:3, 0])
            frame[:3, 3] = contact
            local = _local(points, frame)
            half = THREE_FINGER_WIDTH / 2 + m
            total += _inside_box(local, [m, -half, -back], [m + THREE_FINGER_THICKNESS + CLOSING_CLEARANCE,
                                                            half, 0.005])
        return total
    local = _local(points, T)
    half_x = two_finger.finger_width / 2 + m
    reach = m + two_finger.finger_thickness + CLOSING_CLEARANCE
    w = candidate.width / 2
    below = 0.005  # m: the pad reaches a little below the grasp centre
    return (_inside_box(local, [-half_x, w + m, -back], [half_x, w + reach, below])
            + _inside_box(local, [-half_x, -w - reach, -back], [half_x, -w - m, below]))


def mark_collisions(
    candidates: list[Candidate], points: npt.NDArray[np.float64], two_finger: GripperSpec, cup_radius: float,
    config: CollisionConfig,
) -> None:
    """Set ``prefilter`` to COLLIDING on every candidate whose gripper meets more than ``max_points``
    (its ``note`` says how many)."""
    for c in candidates:
        n = colliding_points(c, points, two_finger, cup_radius, config)
        if n > config.max_points:
            c.prefilter = int(Prefilter.COLLIDING)
            c.note = f"{n} scene points inside the gripper (more than {config.max_points})"
