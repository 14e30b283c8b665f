"""Collision validation of GPA candidates (seed 000 §3: "simple collision detection").

Each candidate's gripper is a few volumes in the grasp frame (the cup and its stem; each
two-finger finger's path down to its contact; the three-finger hand's open fingers as they
come down); a candidate collides when more than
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
# The three-finger hand's open finger (three_finger_hand.urdf, FINGER_OPEN -0.35 rad): (distance from
# the approach axis, height along the approach from the contacts) of its palm joint and its tip, m.
_OPEN = -0.35
OPEN_BASE = (0.035, 0.020 - 0.095)
OPEN_TIP = (0.035 - 0.09 * np.sin(_OPEN), 0.020 + 0.09 * np.cos(_OPEN) - 0.095)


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
        return _open_fingers_points(_local(points, T), m, back)
    local = _local(points, T)
    half_x = two_finger.finger_width / 2 + m
    reach = m + two_finger.finger_thickness + CLOSING_CLEARANCE
    w = candidate.width / 2
    below = 0.005  # m: the pad reaches a little below the grasp centre
    return (_inside_box(local, [-half_x, w + m, -back], [half_x, w + reach, below])
            + _inside_box(local, [-half_x, -w - reach, -back], [half_x, -w - m, below]))


def _open_fingers_points(local: npt.NDArray[np.float64], m: float, back: float) -> int:
    """Points (grasp frame, +z the approach) the project hand's open fingers sweep on the way down.

    The hand opens to one spread whatever the object (``sim.hands.FINGER_OPEN``): finger k stands
    at 120k deg about the approach (grasp x points at the first contact, as finger 0), its centre
    line from the palm joint (35 mm out, 75 mm above the contacts) to the tip (66 mm out, 9.6 mm
    below them). Moving straight down, it sweeps at each height everything between its centre
    line there (less half its thickness) and its tip's outer face.
    """
    z = local[:, 2]
    total = 0
    for k in range(3):
        angle = np.radians(120.0 * k)
        radial = local[:, 0] * np.cos(angle) + local[:, 1] * np.sin(angle)
        tangential = -local[:, 0] * np.sin(angle) + local[:, 1] * np.cos(angle)
        height = np.clip(z, OPEN_BASE[1], OPEN_TIP[1])
        line = OPEN_BASE[0] + (height - OPEN_BASE[1]) * (OPEN_TIP[0] - OPEN_BASE[0]) / (OPEN_TIP[1] - OPEN_BASE[1])
        half = THREE_FINGER_THICKNESS / 2 + m
        inside = ((z >= -back) & (z <= OPEN_TIP[1] + m) & (np.abs(tangential) <= THREE_FINGER_WIDTH / 2 + m)
                  & (radial >= line - half) & (radial <= OPEN_TIP[0] + half))
        total += int(np.count_nonzero(inside))
    return total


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
