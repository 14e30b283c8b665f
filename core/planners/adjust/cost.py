"""The seed's grasp cost (seed 004 §5): seven named terms per pose, vectorised over poses and points.

For P poses at once: the KD-tree hands each pose the cloud points within the box model's
radius of its origin; every (pose, point) pair is mapped into that pose's grasp frame in
one array operation, tested against the five boxes, and reduced per pose with
``np.bincount``. No Python loop runs over points (nor over poses).

The terms, in ``COST_TERMS`` order (seed 004 §5; the seed's G_x forward, G_y between the
fingertips and G_z = G_x × G_y are our z, y and −x):

1. ``point_cost`` = (points in the target box)^(1/4);
2. ``normals`` = Σ over target-box points of 1 − cos²(2θ − π/2), θ the angle between G_y and
   the point's normal (= cos²(2θ): 1 for a normal along or across G_y, 0 at 45°);
3. ``symmetry`` = min/max of the four quadrant counts of the space-box points in the G_yz
   plane, times min(count, 20);
4. ``centroid_error`` = distance from the palm's front centre to the centroid of the space-box
   points, m;
5. ``collision_count`` = points in the palm or finger boxes;
6. ``translation_cost`` = squared distance from the initial pose, m²;
7. ``rotation_cost`` = (φ / (π/2))^10, φ the rotation angle from the initial pose.

The cost is Σ wᵢ·termᵢ with the seed's weights [-0.01, -0.3, -0.1, 10, 1, 1, 1]. A pose whose
collision boxes reach below the table (``table_z + table_clearance``) is infeasible: cost +inf.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.planners.adjust.cloud import PreparedCloud
from core.planners.adjust.config import COST_TERMS, AdjustConfig
from core.planners.adjust.gripper_model import BOX_NAMES, COLLISION_BOXES, GripperBoxModel

SYMMETRY_CAP = 20  # seed 004 §5: f(p) = min(point_count, 20)
ROTATION_POWER = 10  # seed 004 §5: (φ / (π/2))^10
_QUADRANTS = 4
_TARGET = BOX_NAMES.index("target")
_SPACE = BOX_NAMES.index("space")
_COLLISION = [BOX_NAMES.index(name) for name in COLLISION_BOXES]


@dataclass(frozen=True)
class PoseCosts:
    """The cost of P poses.

    Attributes:
        terms: (P, 7) float64, the seven terms in ``COST_TERMS`` order (units there).
        feasible: (P,) bool, False where the gripper would reach below the table.
        total: (P,) float64, Σ wᵢ·termᵢ; +inf where infeasible.
        contact: (P,) bool, True where any cloud point lies in any box of the model.
    """

    terms: npt.NDArray[np.float64]
    feasible: npt.NDArray[np.bool_]
    total: npt.NDArray[np.float64]
    contact: npt.NDArray[np.bool_]

    def term(self, name: str) -> npt.NDArray[np.float64]:
        """(P,) one named term."""
        return self.terms[:, COST_TERMS.index(name)]


def empty_centroid_error(model: GripperBoxModel, config: AdjustConfig) -> float:
    """centroid_error of a pose with no point in its space box: the configured figure, else
    the space box's depth (the largest error a point between the fingers can have), m."""
    if config.empty_centroid_error is not None:
        return float(config.empty_centroid_error)
    lower, upper = model.box("space")
    return float(upper[2] - lower[2])


def rotation_angle(R_a: npt.NDArray[np.float64], R_b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(P,) angle of the rotation between (3, 3) ``R_a`` and each of (P, 3, 3) ``R_b``, rad."""
    trace = np.einsum("ij,pij->p", R_a, R_b)
    return np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))


def _pairs(cloud: PreparedCloud, centres: npt.NDArray[np.float64], radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(pose index, point index) of every cloud point within ``radius`` of each pose centre."""
    neighbours = cloud.tree.query_ball_point(centres, r=radius, return_sorted=False)
    lengths = np.fromiter((len(n) for n in neighbours), dtype=np.intp, count=len(neighbours))
    pose_index = np.repeat(np.arange(len(neighbours), dtype=np.intp), lengths)
    point_index = np.fromiter(itertools.chain.from_iterable(neighbours), dtype=np.intp, count=int(lengths.sum()))
    return pose_index, point_index


def _inside_boxes(local: npt.NDArray[np.float64], model: GripperBoxModel) -> npt.NDArray[np.bool_]:
    """(n, 5) bool: each grasp-frame point (n, 3) inside each box (one axis at a time: faster
    than one broadcast over (n, 5, 3))."""
    inside = (local[:, 0:1] >= model.lower[:, 0]) & (local[:, 0:1] <= model.upper[:, 0])
    for axis in (1, 2):
        inside &= (local[:, axis : axis + 1] >= model.lower[:, axis]) & (local[:, axis : axis + 1] <= model.upper[:, axis])
    return inside


def _lowest_z(model: GripperBoxModel, poses: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(P,) world z of the lowest corner of the collision boxes."""
    corners = np.concatenate([model.corners(name) for name in COLLISION_BOXES])  # (24, 3)
    z = np.einsum("pj,cj->pc", poses[:, 2, :3], corners) + poses[:, 2, 3:4]
    return z.min(axis=1)


def evaluate_poses(
    cloud: PreparedCloud,
    model: GripperBoxModel,
    poses: npt.ArrayLike,
    T_initial: npt.ArrayLike,
    config: AdjustConfig,
) -> PoseCosts:
    """The seven terms and the weighted cost of each pose.

    Args:
        cloud: the prepared view.
        model: the gripper's boxes.
        poses: (P, 4, 4) candidate ``T_world_grasp``.
        T_initial: (4, 4) the intended pose (for the translation and rotation terms).
        config: weights and the table clearance.

    Returns:
        PoseCosts over the P poses.
    """
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    T_initial = np.asarray(T_initial, dtype=np.float64)
    n_poses = poses.shape[0]
    centres = poses[:, :3, 3]
    R = poses[:, :3, :3]
    hull_centre, hull_radius = model.hull_sphere
    pose_index, point_index = _pairs(cloud, centres + R @ hull_centre, hull_radius)
    offsets = cloud.points[point_index] - centres[pose_index]
    local = np.einsum("nji,nj->ni", R[pose_index], offsets)  # R^T (p - t): grasp-frame points
    # Many points of the ball lie outside every box: keep those in the boxes' hull.
    hull_lower, hull_upper = model.hull
    near = np.all((local >= hull_lower) & (local <= hull_upper), axis=1)
    pose_index, point_index, local = pose_index[near], point_index[near], local[near]
    inside = _inside_boxes(local, model)  # (n, 5)

    def per_pose(weights: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return np.bincount(pose_index, weights=weights, minlength=n_poses)

    in_target = inside[:, _TARGET]
    in_space = inside[:, _SPACE]
    target_count = per_pose(in_target)
    # cos of the angle between G_y (the pose's y axis in the world) and each point's normal.
    cos = np.einsum("ni,ni->n", cloud.normals[point_index], R[pose_index, :, 1])
    alignment = 1.0 - 4.0 * cos**2 * (1.0 - cos**2)  # 1 - cos²(2θ - π/2) = 1 - sin²(2θ)
    normals = per_pose(np.where(in_target, alignment, 0.0))
    quadrant = 2 * (local[:, 1] >= 0.0) + (local[:, 0] >= 0.0)
    quadrant_counts = np.bincount(
        pose_index[in_space] * _QUADRANTS + quadrant[in_space], minlength=n_poses * _QUADRANTS
    ).reshape(n_poses, _QUADRANTS)
    space_count = quadrant_counts.sum(axis=1).astype(np.float64)
    highest = quadrant_counts.max(axis=1)
    symmetry = np.where(
        highest > 0, quadrant_counts.min(axis=1) / np.maximum(highest, 1), 0.0
    ) * np.minimum(space_count, SYMMETRY_CAP)
    space_sum = np.stack([per_pose(np.where(in_space, local[:, axis], 0.0)) for axis in range(3)], axis=1)
    centroid = space_sum / np.maximum(space_count, 1.0)[:, None]
    empty_error = empty_centroid_error(model, config)
    centroid_error = np.where(
        space_count > 0, np.linalg.norm(centroid - model.palm_front_centre, axis=1), empty_error
    )
    collision = per_pose(np.any(inside[:, _COLLISION], axis=1))
    contact = per_pose(np.any(inside, axis=1)) > 0
    translation = np.sum((centres - T_initial[:3, 3]) ** 2, axis=1)
    rotation = (rotation_angle(T_initial[:3, :3], R) / (np.pi / 2.0)) ** ROTATION_POWER
    terms = np.stack(
        [target_count**0.25, normals, symmetry, centroid_error, collision, translation, rotation], axis=1
    )
    feasible = _lowest_z(model, poses) >= cloud.table_z + config.table_clearance
    total = np.where(feasible, terms @ np.asarray(config.weights), np.inf)
    return PoseCosts(terms, feasible, total, contact)


def points_in_box(
    cloud: PreparedCloud, model: GripperBoxModel, T_world_grasp: npt.ArrayLike, name: str
) -> npt.NDArray[np.float64]:
    """(M, 3) grasp-frame coordinates of the cloud points inside one box of the pose, m."""
    T = np.asarray(T_world_grasp, dtype=np.float64)
    hull_centre, hull_radius = model.hull_sphere
    index = cloud.tree.query_ball_point(T[:3, :3] @ hull_centre + T[:3, 3], r=hull_radius, return_sorted=False)
    local = (cloud.points[np.asarray(index, dtype=np.intp)] - T[:3, 3]) @ T[:3, :3]
    lo, hi = model.box(name)
    return local[np.all((local >= lo) & (local <= hi), axis=1)]
