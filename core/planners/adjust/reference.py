"""A naive per-pose, per-point loop of the seed 004 cost: the tests' oracle, the benchmark's baseline.

It shares no code with ``cost.py`` beyond the box model's corners: every point is mapped
into the grasp frame with its own matrix product and tested box by box in Python.
:func:`reference_costs` wraps it as a drop-in for ``evaluate_poses`` so that the same
search can run on the naive cost (``adjust_on_cloud(..., evaluate=reference_costs)``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from core.planners.adjust.cloud import PreparedCloud
from core.planners.adjust.config import AdjustConfig
from core.planners.adjust.cost import PoseCosts
from core.planners.adjust.gripper_model import GripperBoxModel


def _inside(point: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    return all(lower[i] <= point[i] <= upper[i] for i in range(3))


def reference_terms(
    points: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    table_z: float,
    model: GripperBoxModel,
    T_world_grasp: npt.NDArray[np.float64],
    T_initial: npt.NDArray[np.float64],
    config: AdjustConfig,
) -> tuple[list[float], float]:
    """The seven terms (``COST_TERMS`` order) and the weighted cost of one pose, by loops."""
    R = T_world_grasp[:3, :3]
    t = T_world_grasp[:3, 3]
    boxes = {name: model.box(name) for name in ("palm", "finger_neg", "finger_pos", "space", "target")}
    target_count = 0
    normals_sum = 0.0
    quadrants = [0, 0, 0, 0]
    space_points = []
    collisions = 0
    for point, normal in zip(points, normals):
        local = R.T @ (point - t)
        if _inside(local, *boxes["target"]):
            target_count += 1
            cos_theta = float(np.dot(normal, R[:, 1]) / np.linalg.norm(normal))
            theta = math.acos(max(-1.0, min(1.0, cos_theta)))
            normals_sum += 1.0 - math.cos(2.0 * theta - math.pi / 2.0) ** 2
        if _inside(local, *boxes["space"]):
            space_points.append(local)
            quadrants[(2 if local[1] >= 0 else 0) + (1 if local[0] >= 0 else 0)] += 1
        if any(_inside(local, *boxes[name]) for name in ("palm", "finger_neg", "finger_pos")):
            collisions += 1
    count = len(space_points)
    symmetry = (min(quadrants) / max(quadrants) * min(count, 20)) if max(quadrants) > 0 else 0.0
    if count:
        centroid = sum(space_points) / count
        centroid_error = float(np.linalg.norm(centroid - model.palm_front_centre))
    else:
        lower, upper = boxes["space"]
        centroid_error = config.empty_centroid_error if config.empty_centroid_error is not None else float(upper[2] - lower[2])
    translation = float(np.sum((t - T_initial[:3, 3]) ** 2))
    relative = T_initial[:3, :3].T @ R
    phi = math.acos(max(-1.0, min(1.0, (np.trace(relative) - 1.0) / 2.0)))
    rotation = (phi / (math.pi / 2.0)) ** 10
    terms = [target_count**0.25, normals_sum, symmetry, centroid_error, float(collisions), translation, rotation]
    lowest = min(
        (R @ corner + t)[2] for name in ("palm", "finger_neg", "finger_pos") for corner in model.corners(name)
    )
    if lowest < table_z + config.table_clearance:
        return terms, math.inf
    return terms, float(sum(w * v for w, v in zip(config.weights, terms)))


def reference_contact(points: npt.NDArray[np.float64], model: GripperBoxModel, T_world_grasp: npt.NDArray[np.float64]) -> bool:
    """True if any point lies in any box of the pose, by a loop."""
    R, t = T_world_grasp[:3, :3], T_world_grasp[:3, 3]
    boxes = [model.box(name) for name in ("palm", "finger_neg", "finger_pos", "space", "target")]
    return any(_inside(R.T @ (point - t), lo, hi) for point in points for lo, hi in boxes)


def reference_costs(
    cloud: PreparedCloud,
    model: GripperBoxModel,
    poses: npt.ArrayLike,
    T_initial: npt.ArrayLike,
    config: AdjustConfig,
) -> PoseCosts:
    """``evaluate_poses`` by loops over poses and points (same arguments, same record)."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    T_initial = np.asarray(T_initial, dtype=np.float64)
    rows = [reference_terms(cloud.points, cloud.normals, cloud.table_z, model, T, T_initial, config) for T in poses]
    terms = np.array([row[0] for row in rows], dtype=np.float64).reshape(-1, 7)
    total = np.array([row[1] for row in rows], dtype=np.float64)
    contact = np.array([reference_contact(cloud.points, model, T) for T in poses], dtype=bool)
    return PoseCosts(terms, np.isfinite(total), total, contact)
