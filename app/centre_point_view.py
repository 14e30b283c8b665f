"""What the browser draws on a selected centre-point candidate (seed 003 §3.3): the centre,
the three region points A, B, C, the plane through them and its normal. No viser here.

The centre-point planner (``core.planners.centre_point``) stores the centre and A, B, C as
the candidate's four contacts, and approaches along −n: the normal is −(grasp z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.grasps import GraspSet
from core.planners.centre_point import KEY_PREFIX, N_CONTACTS, STATUS_MEANINGS, status_of

NORMAL_LENGTH = 0.06  # m, the drawn normal
PLANE_MARGIN = 1.25  # the drawn plane reaches this far beyond the farthest of A, B, C
MIN_PLANE_HALF = 0.01  # m


@dataclass(frozen=True)
class CentrePointParts:
    """The drawable parts of one centre-point candidate (world frame, metres).

    Attributes:
        centre: (3,) the centre point on the plane.
        region_points: (3, 3) A, B, C (rows with NaN where a region was empty).
        normal: (3,) the unit plane normal (facing up).
        plane: (4, 3) corners of a square patch of the plane around the centre, in order.
        normal_segment: (1, 2, 3) the normal drawn from the centre.
        status: the candidate's status (``core.planners.centre_point.STATUSES``).
        meaning: one line saying what the status means.
    """

    centre: npt.NDArray[np.float64]
    region_points: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    plane: npt.NDArray[np.float64]
    normal_segment: npt.NDArray[np.float64]
    status: str
    meaning: str


def centre_point_parts(grasps: GraspSet, index: int) -> CentrePointParts | None:
    """The parts of candidate ``index``, or None when it is not a centre-point candidate."""
    if grasps.planner != "centre_point" or not str(grasps.keys[index]).startswith(f"{KEY_PREFIX}:"):
        return None
    if grasps.contacts_world.shape[1] < N_CONTACTS:
        return None
    T = grasps.T_world_grasp[index]
    centre = grasps.contacts_world[index, 0].astype(np.float64)
    region_points = grasps.contacts_world[index, 1:N_CONTACTS].astype(np.float64)
    normal = -T[:3, 2]
    u, v = T[:3, 0], T[:3, 1]  # both in the plane (perpendicular to the normal)
    finite = region_points[np.all(np.isfinite(region_points), axis=1)]
    reach = float(np.linalg.norm(finite - centre, axis=1).max()) if len(finite) else 0.0
    half = max(PLANE_MARGIN * reach, MIN_PLANE_HALF)
    plane = np.stack([centre + half * (su * u + sv * v) for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    segment = np.stack([centre, centre + NORMAL_LENGTH * normal])[None]
    status = status_of(grasps.subset([index]))[0] if "status" in grasps.feature_names else "ok"
    return CentrePointParts(centre, region_points, normal, plane, segment, status, STATUS_MEANINGS[status])
