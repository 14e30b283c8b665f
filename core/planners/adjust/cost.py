"""The seed's grasp cost (seed 004 §5): seven named terms per pose, vectorised over poses and points.

For P poses at once: one KD-tree query picks the cloud points near the batch, every
(pose, point) pair is mapped into that pose's grasp frame in one batched matrix product,
tested against the five boxes, and reduced per pose along the point axis (in blocks of
at most ``_PAIR_BUDGET`` pairs). No Python loop runs over points (nor over poses).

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
_TARGET_BIT = np.uint8(1 << _TARGET)
_SPACE_BIT = np.uint8(1 << _SPACE)
_COLLISION_BITS = np.uint8(sum(1 << BOX_NAMES.index(name) for name in COLLISION_BOXES))
_PAIR_BUDGET = 400_000  # (pose, point) pairs per dense block (bounds memory: ~60 MB)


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


def _near_points(cloud: PreparedCloud, centres: npt.NDArray[np.float64], radius: float) -> npt.NDArray[np.intp]:
    """Indices of the cloud points within ``radius`` of any of the (P, 3) ``centres``: one ball
    query around their midpoint, wide enough for the farthest of them (a superset)."""
    middle = (centres.min(axis=0) + centres.max(axis=0)) / 2.0
    spread = float(np.linalg.norm(centres - middle, axis=1).max())
    return np.asarray(cloud.tree.query_ball_point(middle, r=radius + spread, return_sorted=True), dtype=np.intp)


def _inside_bits(local: npt.NDArray[np.float64], model: GripperBoxModel) -> npt.NDArray[np.uint8]:
    """(P, M) uint8: bit j set where the grasp-frame point of (P, M, 3) ``local`` lies in box j.

    Two binary searches per axis against the boxes' bounds and one table look-up replace
    the 30 comparisons of a (P, M, 5, 3) broadcast."""
    inside = None
    for axis, (bounds, table) in enumerate(model.axis_tables):
        c = local[..., axis]
        slot = np.searchsorted(bounds, c, side="left") + np.searchsorted(bounds, c, side="right")
        inside = table[slot] if inside is None else inside & table[slot]
    assert inside is not None
    return inside


def _lowest_z(model: GripperBoxModel, poses: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(P,) world z of the lowest corner of the collision boxes."""
    z = poses[:, 2, :3] @ model.collision_corners.T + poses[:, 2, 3:4]  # (P, 24)
    return z.min(axis=1)


def _box_sums(cloud: PreparedCloud, model: GripperBoxModel, poses: npt.NDArray[np.float64]) -> tuple[np.ndarray, ...]:
    """Per pose of (P, 4, 4): target count, normals sum, (P, 4) quadrant counts of the space
    box, (P, 3) sum of its grasp-frame points, collision count, contact (any point in any box).

    The KD-tree picks the points near the batch; every (pose, point) pair is then one
    element of a dense (P, M) array."""
    n_poses = poses.shape[0]
    centres, R = poses[:, :3, 3], poses[:, :3, :3]
    hull_centre, hull_radius = model.hull_sphere
    index = _near_points(cloud, centres + R @ hull_centre, hull_radius)
    if index.size == 0:
        zeros = np.zeros(n_poses)
        return zeros, zeros, np.zeros((n_poses, _QUADRANTS), np.int64), np.zeros((n_poses, 3)), zeros, zeros > 0
    local = np.matmul(cloud.points[index][None] - centres[:, None], R)  # (P, M, 3): R^T (p - t) per point
    inside = _inside_bits(local, model)  # (P, M) box bits
    in_target = (inside & _TARGET_BIT) > 0
    in_space = (inside & _SPACE_BIT) > 0
    # cos of the angle between G_y (each pose's y axis in the world) and each point's normal.
    cos = R[:, :, 1] @ cloud.normals[index].T  # (P, M)
    cos2 = cos * cos
    alignment = 1.0 - 4.0 * cos2 * (1.0 - cos2)  # 1 - cos²(2θ - π/2) = 1 - sin²(2θ)
    # Quadrant 2·(y >= 0) + (x >= 0) of each space-box point, counted per pose in one bincount.
    quadrant = 2 * (local[..., 1] >= 0.0) + (local[..., 0] >= 0.0)
    pose_of = np.broadcast_to(np.arange(n_poses)[:, None], in_space.shape)
    quadrant_counts = np.bincount(
        (_QUADRANTS * pose_of + quadrant)[in_space], minlength=_QUADRANTS * n_poses
    ).reshape(n_poses, _QUADRANTS)
    return (
        np.count_nonzero(in_target, axis=1).astype(np.float64),
        np.where(in_target, alignment, 0.0).sum(axis=1),
        quadrant_counts,
        np.einsum("pmi,pm->pi", local, in_space),
        np.count_nonzero(inside & _COLLISION_BITS, axis=1).astype(np.float64),
        np.any(inside, axis=1),
    )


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
    centres = poses[:, :3, 3]
    R = poses[:, :3, :3]
    chunk = max(1, _PAIR_BUDGET // max(len(cloud), 1))
    if poses.shape[0] <= chunk:  # the usual case: one block, nothing to join
        target_count, normals, quadrant_counts, space_sum, collision, contact = _box_sums(cloud, model, poses)
    else:
        parts = [_box_sums(cloud, model, poses[i : i + chunk]) for i in range(0, poses.shape[0], chunk)]
        target_count, normals, quadrant_counts, space_sum, collision, contact = (
            np.concatenate(column) for column in zip(*parts)
        )
    space_count = quadrant_counts.sum(axis=1).astype(np.float64)
    highest = quadrant_counts.max(axis=1)
    symmetry = np.where(
        highest > 0, quadrant_counts.min(axis=1) / np.maximum(highest, 1), 0.0
    ) * np.minimum(space_count, SYMMETRY_CAP)
    centroid = space_sum / np.maximum(space_count, 1.0)[:, None]
    empty_error = empty_centroid_error(model, config)
    centroid_error = np.where(
        space_count > 0, np.linalg.norm(centroid - model.palm_front_centre, axis=1), empty_error
    )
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
