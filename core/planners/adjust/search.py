"""The seed's pose search (seed 004 §4, Algorithm 1): start poses, a brief descent, a deep one.

Start poses: ``local`` — the intended pose and the two ±45° rotations of it about the world
z axis; ``global`` — an m × m grid of cell c in world x, y centred on the intended pose,
each at 0° and ±45° about world z. A start whose fingers would reach below the table is
raised until they clear it; starts with no cloud point in any box are dropped. Every
start gets ``brief_steps`` steps of coordinate-wise descent; the ``deep_poses`` best continue
until no step improves them, or ``max_steps`` steps in all.

One descent step visits the dimensions x, y, z (world translation) and yaw (rotation about
world z through the grasp origin) in turn; along each it evaluates ±1 … ±``steps_each_way``
increments of t (m) or r (rad) and keeps the best pose, if it is better than the current one.
Every pose of a batch descends at once: each dimension is one call of the vectorised cost.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.grasps import GripperSpec
from core.planners.adjust.cloud import EmptyCloudError, PreparedCloud, prepare_cloud
from core.planners.adjust.config import COST_TERMS, DIMENSIONS, AdjustConfig
from core.planners.adjust.cost import PoseCosts, evaluate_poses
from core.planners.adjust.gripper_model import GripperBoxModel, box_model

STATUSES = ("adjusted", "unchanged", "no_contact", "no_points")
_IMPROVEMENT = 1e-12  # a step must lower the cost by more than this
# (cloud, model, poses (P, 4, 4), T_initial (4, 4), config) -> PoseCosts
PoseEvaluator = Callable[[PreparedCloud, GripperBoxModel, np.ndarray, np.ndarray, AdjustConfig], PoseCosts]


@dataclass(frozen=True)
class AdjustmentResult:
    """The outcome of adjusting one grasp.

    Attributes:
        status: ``adjusted`` (a better pose was found), ``unchanged`` (the intended pose is
            the best), ``no_contact`` (no start pose touches a point) or ``no_points`` (the
            view is empty above the table).
        reason: one line for people.
        T_initial: (4, 4) the intended pose.
        T_adjusted: (4, 4) the chosen pose (= T_initial unless ``adjusted``).
        width: the finger opening to run the chosen pose with, m: the box model's opening (the
            pose was searched with the fingers that far apart), or the planned width if unchanged.
        terms_before: (7,) the cost terms at the intended pose (``COST_TERMS`` order).
        terms_after: (7,) the cost terms at the chosen pose.
        cost_before: weighted cost at the intended pose (+inf if infeasible).
        cost_after: weighted cost at the chosen pose.
        path: (S, 4, 4) the winning descent: its start pose, then the pose after every step.
        poses_out: (p, 4, 4) the deeply descended poses, best first (the seed's PosesOut).
        costs_out: (p,) their costs.
        evaluations: poses whose cost was computed.
    """

    status: str
    reason: str
    T_initial: npt.NDArray[np.float64]
    T_adjusted: npt.NDArray[np.float64]
    width: float
    terms_before: npt.NDArray[np.float64]
    terms_after: npt.NDArray[np.float64]
    cost_before: float
    cost_after: float
    path: npt.NDArray[np.float64]
    poses_out: npt.NDArray[np.float64]
    costs_out: npt.NDArray[np.float64]
    evaluations: int

    def terms_dict(self, which: str = "after") -> dict[str, float]:
        """{term name: value} of ``before`` or ``after``."""
        values = self.terms_before if which == "before" else self.terms_after
        return {name: float(v) for name, v in zip(COST_TERMS, values)}

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary (poses as nested lists)."""
        return {
            "status": self.status,
            "reason": self.reason,
            "T_initial": self.T_initial.tolist(),
            "T_adjusted": self.T_adjusted.tolist(),
            "width": float(self.width),
            "cost_before": _finite_or_none(self.cost_before),
            "cost_after": _finite_or_none(self.cost_after),
            "terms_before": self.terms_dict("before"),
            "terms_after": self.terms_dict("after"),
            "path": self.path.tolist(),
            "evaluations": int(self.evaluations),
        }


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def yaw_about_world_z(poses: npt.NDArray[np.float64], angles: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(P, 4, 4) each pose rotated by its angle (rad) about the world z axis through its origin."""
    angles = np.broadcast_to(np.asarray(angles, dtype=np.float64), poses.shape[:1])
    c, s = np.cos(angles), np.sin(angles)
    Rz = np.zeros((angles.shape[0], 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    moved = poses.copy()
    moved[:, :3, :3] = np.einsum("pij,pjk->pik", Rz, poses[:, :3, :3])
    return moved


def start_poses(T_intended: npt.ArrayLike, config: AdjustConfig) -> npt.NDArray[np.float64]:
    """(S, 4, 4) the search's start poses (local: 3; global: 3·m², the intended pose first)."""
    T = np.asarray(T_intended, dtype=np.float64)
    angles = np.array([0.0, config.rotation_offset, -config.rotation_offset])
    if config.search == "local":
        offsets = np.zeros((1, 2))
    else:
        ticks = (np.arange(config.grid_size) - (config.grid_size - 1) / 2.0) * config.grid_cell
        gx, gy = np.meshgrid(ticks, ticks, indexing="ij")
        offsets = np.stack([gx.ravel(), gy.ravel()], axis=1)
        offsets = offsets[np.argsort(np.hypot(offsets[:, 0], offsets[:, 1]), kind="stable")]
    shifted = np.repeat(T[None], offsets.shape[0], axis=0)
    shifted[:, :2, 3] += offsets
    poses = np.concatenate([yaw_about_world_z(shifted, a) for a in angles])
    order = np.arange(poses.shape[0]).reshape(len(angles), -1).T.ravel()  # each grid point's 3 angles together
    return poses[order]


def lift_above_table(poses: npt.NDArray[np.float64], model: GripperBoxModel, floor_z: float) -> npt.NDArray[np.float64]:
    """(P, 4, 4) each pose raised along world z just enough for its collision boxes to clear ``floor_z``."""
    lowest = (poses[:, 2, :3] @ model.collision_corners.T + poses[:, 2, 3:4]).min(axis=1)
    lifted = poses.copy()
    lifted[:, 2, 3] += np.maximum(floor_z - lowest, 0.0) + 1e-9 * (lowest < floor_z)
    return lifted


def _moved(poses: npt.NDArray[np.float64], dimension: int, amounts: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(P, 4, 4) poses moved by their amount along one descent dimension."""
    if DIMENSIONS[dimension] == "yaw":
        return yaw_about_world_z(poses, amounts)
    moved = poses.copy()
    moved[:, dimension, 3] += amounts
    return moved


class _Descent:
    """Coordinate-wise descent of a batch of poses (all dimensions vectorised over the batch)."""

    def __init__(
        self, cloud: PreparedCloud, model: GripperBoxModel, T_initial: np.ndarray, config: AdjustConfig,
        evaluate: PoseEvaluator = evaluate_poses,
    ):
        self.cloud, self.model, self.T_initial, self.config = cloud, model, T_initial, config
        self.evaluate = evaluate
        k = np.arange(1, config.steps_each_way + 1, dtype=np.float64)
        self.multiples = np.concatenate([-k[::-1], k])  # e.g. [-2, -1, 1, 2]
        self.evaluations = 0

    def costs(self, poses: np.ndarray) -> PoseCosts:
        self.evaluations += poses.shape[0]
        return self.evaluate(self.cloud, self.model, poses, self.T_initial, self.config)

    def step(self, poses: np.ndarray, costs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One pass over the dimensions; returns new poses, costs and which poses improved."""
        poses, costs = poses.copy(), costs.copy()
        improved = np.zeros(poses.shape[0], dtype=bool)
        n_tries = self.multiples.shape[0]
        for dimension, name in enumerate(DIMENSIONS):
            size = self.config.step_rotation if name == "yaw" else self.config.step_translation
            amounts = np.repeat(self.multiples[None] * size, poses.shape[0], axis=0)  # (P, T)
            tries = _moved(np.repeat(poses, n_tries, axis=0), dimension, amounts.ravel())
            tried = self.costs(tries).total.reshape(-1, n_tries)
            best = np.argmin(tried, axis=1)
            best_cost = tried[np.arange(poses.shape[0]), best]
            better = best_cost < costs - _IMPROVEMENT
            chosen = tries.reshape(-1, n_tries, 4, 4)[np.arange(poses.shape[0]), best]
            poses[better] = chosen[better]
            costs[better] = best_cost[better]
            improved |= better
        return poses, costs, improved

    def run(self, poses: np.ndarray, costs: np.ndarray, steps: int, paths: list[list[np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``steps`` steps; each pose stops when a step does not improve it."""
        active = np.isfinite(costs)
        for _ in range(steps):
            if not active.any():
                break
            index = np.flatnonzero(active)
            new_poses, new_costs, improved = self.step(poses[index], costs[index])
            poses[index], costs[index] = new_poses, new_costs
            for i in index[improved]:
                paths[i].append(poses[i].copy())
            active[index[~improved]] = False
        return poses, costs


def _unchanged(status: str, reason: str, T: np.ndarray, width: float, terms: np.ndarray, cost: float, evaluations: int) -> AdjustmentResult:
    return AdjustmentResult(
        status=status, reason=reason, T_initial=T, T_adjusted=T.copy(), width=float(width),
        terms_before=terms, terms_after=terms.copy(), cost_before=cost, cost_after=cost,
        path=T[None].copy(), poses_out=np.zeros((0, 4, 4)), costs_out=np.zeros(0), evaluations=evaluations,
    )


def adjust_on_cloud(
    cloud: PreparedCloud,
    T_intended: npt.ArrayLike,
    width: float,
    gripper: GripperSpec,
    config: AdjustConfig,
    model: GripperBoxModel | None = None,
    evaluate: PoseEvaluator = evaluate_poses,
) -> AdjustmentResult:
    """Adjust one grasp on a prepared cloud (Algorithm 1 of seed 004).

    Args:
        cloud: the view, prepared by :func:`prepare_cloud`.
        T_intended: (4, 4) the planned grasp pose.
        width: its planned opening, m (kept unless the pose is adjusted).
        gripper: the two-finger gripper (sizes the box model).
        config: the search and cost settings.
        model: a box model to use instead of the one cut from ``gripper``.
        evaluate: the cost of a batch of poses (the vectorised ``evaluate_poses``; the
            benchmark passes the naive ``reference.reference_costs``).

    Returns:
        AdjustmentResult.
    """
    T = np.asarray(T_intended, dtype=np.float64)
    model = box_model(gripper, config.box_model) if model is None else model
    descent = _Descent(cloud, model, T, config, evaluate)
    before = descent.costs(T[None])
    terms_before, cost_before = before.terms[0], float(before.total[0])
    starts = lift_above_table(start_poses(T, config), model, cloud.table_z + config.table_clearance)
    start_costs = descent.costs(starts)
    keep = start_costs.contact & start_costs.feasible
    if not keep.any():
        return _unchanged("no_contact", "no start pose has a cloud point in any box of the gripper", T, width,
                          terms_before, cost_before, descent.evaluations)
    poses, costs = starts[keep].copy(), start_costs.total[keep].copy()
    paths = [[pose.copy()] for pose in poses]
    poses, costs = descent.run(poses, costs, config.brief_steps, paths)
    deep = np.argsort(costs, kind="stable")[: config.deep_poses]
    poses, costs = poses[deep], costs[deep]
    paths = [paths[i] for i in deep]
    poses, costs = descent.run(poses, costs, config.max_steps - config.brief_steps, paths)
    order = np.argsort(costs, kind="stable")
    best = int(order[0])
    if not costs[best] < cost_before - _IMPROVEMENT:
        return _unchanged("unchanged", "no pose found with a lower cost than the intended one", T, width,
                          terms_before, cost_before, descent.evaluations)
    T_best = poses[best]
    after = descent.costs(T_best[None])
    return AdjustmentResult(
        status="adjusted",
        reason=f"cost {cost_before:.4g} -> {float(costs[best]):.4g}",
        T_initial=T,
        T_adjusted=T_best.copy(),
        width=model.opening,
        terms_before=terms_before,
        terms_after=after.terms[0],
        cost_before=cost_before,
        cost_after=float(costs[best]),
        path=np.asarray(paths[best]),
        poses_out=poses[order].copy(),
        costs_out=costs[order].copy(),
        evaluations=descent.evaluations,
    )


def adjust_grasp(
    points_world: npt.ArrayLike,
    table_z: float,
    T_intended: npt.ArrayLike,
    width: float,
    gripper: GripperSpec,
    config: AdjustConfig | None = None,
    source: str = "view",
) -> AdjustmentResult:
    """Adjust one grasp on a raw cloud: prepare it, then :func:`adjust_on_cloud`.

    Args:
        points_world: (N, 3) the view's world points, m (NaN rows ignored).
        table_z: table height, m.
        T_intended: (4, 4) the planned pose.
        width: the planned opening, m.
        gripper: the two-finger gripper.
        config: settings (defaults: the seed's local search).
        source: names the view in the ``no_points`` reason.

    Returns:
        AdjustmentResult; ``no_points`` (pose unchanged, with the reason) for an empty view.
    """
    config = AdjustConfig() if config is None else config
    try:
        cloud = prepare_cloud(points_world, table_z, config, source)
    except EmptyCloudError as exc:
        T = np.asarray(T_intended, dtype=np.float64)
        nan_terms = np.full(len(COST_TERMS), np.nan)
        return _unchanged("no_points", str(exc), T, width, nan_terms, float("nan"), 0)
    return adjust_on_cloud(cloud, T_intended, width, gripper, config)
