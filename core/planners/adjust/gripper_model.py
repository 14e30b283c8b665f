"""The seed's box model of a parallel-jaw gripper (seed 004 Fig. 5), sized from a ``GripperSpec``.

All boxes are axis-aligned in the grasp frame (FORMATS.md: origin midway between the
fingertip pads, +z the approach, +y the closing axis, x = y × z). The seed's frame has G_x
forward and G_y between the fingertips, so its G_x is our z, its G_y our y and its G_z our −x.

- ``palm``: the housing behind the fingers;
- ``finger_neg`` / ``finger_pos``: the two fingers at y = ∓(opening/2 + thickness/2);
- ``space``: everything between the fingers (symmetry and centroid terms);
- ``target``: a small box nested inside ``space``, recessed from the fingertips and the
  fingers' side edges (point and normal terms).

``palm``, ``finger_neg`` and ``finger_pos`` are the collision boxes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from core.grasps import GripperSpec
from core.planners.adjust.config import BoxModelConfig

BOX_NAMES: tuple[str, ...] = ("palm", "finger_neg", "finger_pos", "space", "target")
COLLISION_BOXES: tuple[str, ...] = ("palm", "finger_neg", "finger_pos")


@dataclass(frozen=True)
class GripperBoxModel:
    """Five boxes in the grasp frame.

    Attributes:
        lower: (5, 3) float, each box's minimum corner (x, y, z), m, in ``BOX_NAMES`` order.
        upper: (5, 3) float, each box's maximum corner, m.
        opening: the finger opening the model was built for, m.
        palm_front_centre: (3,) the centre of the palm's front face, m (the centroid term's origin).
    """

    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    opening: float
    palm_front_centre: npt.NDArray[np.float64]

    def box(self, name: str) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(lower (3,), upper (3,)) of the box called ``name``."""
        index = BOX_NAMES.index(name)
        return self.lower[index], self.upper[index]

    @property
    def radius(self) -> float:
        """Distance from the grasp origin to the farthest box corner, m."""
        corners = np.maximum(np.abs(self.lower), np.abs(self.upper))
        return float(np.linalg.norm(corners, axis=1).max())

    @property
    def hull(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(lower (3,), upper (3,)) of the smallest axis-aligned box around all five boxes, m."""
        return self.lower.min(axis=0), self.upper.max(axis=0)

    @cached_property
    def hull_sphere(self) -> tuple[npt.NDArray[np.float64], float]:
        """(centre (3,), radius) of the sphere around the hull, grasp frame, m."""
        lower, upper = self.hull
        return (lower + upper) / 2.0, float(np.linalg.norm(upper - lower) / 2.0)

    @cached_property
    def collision_corners(self) -> npt.NDArray[np.float64]:
        """(24, 3) the corners of the collision boxes (``COLLISION_BOXES``), grasp frame, m."""
        return np.concatenate([self.corners(name) for name in COLLISION_BOXES])

    @cached_property
    def axis_tables(self) -> tuple[tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8]], ...]:
        """Per grasp-frame axis: the sorted box bounds b (k,) and a (2k + 1,) uint8 table of box bits.

        A coordinate c falls in slot ``#(b < c) + #(b <= c)``: even slots are the open
        intervals between bounds, odd ones the bounds themselves, so the closed boxes
        ``lower <= c <= upper`` stay exact. Bit j of a slot's entry is set when box j
        (``BOX_NAMES`` order) holds that slot along this axis. Computed once per model.
        """
        bits = (1 << np.arange(self.lower.shape[0])).astype(np.uint8)
        tables = []
        for axis in range(3):
            bounds = np.unique(np.concatenate([self.lower[:, axis], self.upper[:, axis]]))
            ends = np.concatenate([[bounds[0] - 1.0], bounds, [bounds[-1] + 1.0]])
            samples = np.empty(2 * bounds.size + 1)
            samples[0::2] = (ends[:-1] + ends[1:]) / 2.0  # inside each open interval
            samples[1::2] = bounds  # on each bound
            held = (samples[:, None] >= self.lower[:, axis]) & (samples[:, None] <= self.upper[:, axis])
            tables.append((bounds, (held * bits).sum(axis=1).astype(np.uint8)))
        return tuple(tables)

    def corners(self, name: str) -> npt.NDArray[np.float64]:
        """(8, 3) corners of a box in the grasp frame, m."""
        lo, hi = self.box(name)
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def box_model(gripper: GripperSpec, config: BoxModelConfig | None = None) -> GripperBoxModel:
    """Build the box model of a two-finger ``gripper`` (lengths from the spec, in metres).

    Raises:
        ValueError: the gripper is not a two-finger gripper, or the target box would be empty.
    """
    config = BoxModelConfig() if config is None else config
    if gripper.kind != "two_finger":
        raise ValueError(f"GripperSpec.kind: the adjustment's box model needs a two_finger gripper, got {gripper.kind!r}")
    opening = gripper.max_width if config.opening is None else config.opening
    half_open = opening / 2.0
    tip = config.tip_beyond_origin
    palm_front = tip - gripper.finger_depth
    half_finger_x = gripper.finger_width / 2.0
    palm_x, palm_y, palm_z = gripper.palm_size
    target_half_y = half_open / 2.0 if config.target_half_width is None else config.target_half_width
    target_half_x = half_finger_x - config.target_side_recess
    target_tip = tip - config.target_front_recess
    if target_half_x <= 0 or target_tip <= palm_front or not 0 < target_half_y <= half_open:
        raise ValueError(
            "BoxModelConfig: the recesses leave no target box inside the space between the fingers "
            f"(finger width {gripper.finger_width} m, depth {gripper.finger_depth} m, opening {opening} m)"
        )
    thickness = gripper.finger_thickness
    boxes = {
        "palm": ([-palm_x / 2, -palm_y / 2, palm_front - palm_z], [palm_x / 2, palm_y / 2, palm_front]),
        "finger_neg": ([-half_finger_x, -half_open - thickness, palm_front], [half_finger_x, -half_open, tip]),
        "finger_pos": ([-half_finger_x, half_open, palm_front], [half_finger_x, half_open + thickness, tip]),
        "space": ([-half_finger_x, -half_open, palm_front], [half_finger_x, half_open, tip]),
        "target": ([-target_half_x, -target_half_y, palm_front], [target_half_x, target_half_y, target_tip]),
    }
    lower = np.array([boxes[name][0] for name in BOX_NAMES], dtype=np.float64)
    upper = np.array([boxes[name][1] for name in BOX_NAMES], dtype=np.float64)
    return GripperBoxModel(lower, upper, float(opening), np.array([0.0, 0.0, palm_front]))
