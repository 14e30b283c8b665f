"""Grasp adjustment as a stage after any planner (``core.planners.base.GraspStage``).

``adjust_local`` and ``adjust_global`` adjust the ``limit`` best candidates of a
``GraspSet`` on the scene's own cloud (the head-camera-only variant of seed 004; the
near-field view from the hand is ``sim.hand_camera``). Keys, order, scores, features and
``contacts_px`` (the planner's contact pixels) stay; ``T_world_grasp``, ``width`` and
``contacts_world`` become the adjusted grasp's.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from core.grasps import GraspSet, GripperSpec
from core.planners.adjust.cloud import EmptyCloudError, prepare_cloud
from core.planners.adjust.config import COST_TERMS, AdjustConfig
from core.planners.adjust.gripper_model import box_model
from core.planners.adjust.search import AdjustmentResult, adjust_grasp, adjust_on_cloud
from core.scene import Scene

DEFAULT_LIMIT = 10  # candidates adjusted per set (the best by score); the rest are kept as they are
# The adjustment as named, colourable metrics: each term at the adjusted pose, both costs,
# and how far the grasp moved (NaN for candidates that were not adjusted).
TERM_FEATURES: tuple[str, ...] = (
    *(f"adjust_{name}" for name in COST_TERMS), "adjust_cost_before", "adjust_cost_after", "adjust_shift_mm",
)
TERM_UNITS: dict[str, str] = {
    "adjust_point_cost": "count^0.25", "adjust_normals": "", "adjust_symmetry": "count",
    "adjust_centroid_error": "m", "adjust_collision_count": "count", "adjust_translation_cost": "m²",
    "adjust_rotation_cost": "", "adjust_cost_before": "", "adjust_cost_after": "", "adjust_shift_mm": "mm",
}


def contacts_of(T_world_grasp: npt.NDArray[np.float64], width: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(N, 2, 3) fingertip contacts of two-finger grasps: origin ∓ width/2 along grasp y, m."""
    half = (np.asarray(width, dtype=np.float64) / 2.0)[:, None]
    y_axis = T_world_grasp[:, :3, 1]
    origin = T_world_grasp[:, :3, 3]
    return np.stack([origin - half * y_axis, origin + half * y_axis], axis=1)


def with_poses(grasps: GraspSet, index: npt.ArrayLike, poses: npt.ArrayLike, widths: npt.ArrayLike) -> GraspSet:
    """A copy of ``grasps`` with new poses and widths at ``index`` (contacts follow)."""
    index = np.asarray(index, dtype=np.intp)
    T = grasps.T_world_grasp.copy()
    width = grasps.width.copy()
    contacts = grasps.contacts_world.copy()
    T[index] = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    width[index] = np.asarray(widths, dtype=np.float64)
    if contacts.shape[1] == 2 and index.size:
        contacts[index] = contacts_of(T[index], width[index])
    return GraspSet(
        planner=grasps.planner, kind=grasps.kind, keys=grasps.keys, T_world_grasp=T, width=width,
        contacts_world=contacts, contacts_px=grasps.contacts_px, features=grasps.features,
        feature_names=grasps.feature_names, quality=grasps.quality, scores=grasps.scores,
        prefilter=grasps.prefilter,
    )


def term_columns(keys: npt.ArrayLike, results: dict[str, AdjustmentResult]) -> npt.NDArray[np.float64]:
    """(N, 10) the ``TERM_FEATURES`` of each key (NaN rows for keys without a result; an
    infinite cost, a pose below the table, is NaN too)."""
    keys = np.asarray(keys)
    columns = np.full((keys.shape[0], len(TERM_FEATURES)), np.nan)
    for row, key in enumerate(keys):
        result = results.get(str(key))
        if result is None:
            continue
        shift = 1000.0 * float(np.linalg.norm(result.T_adjusted[:3, 3] - result.T_initial[:3, 3]))
        columns[row] = [*result.terms_after, result.cost_before, result.cost_after, shift]
    columns[~np.isfinite(columns)] = np.nan
    return columns


def with_term_features(grasps: GraspSet, results: dict[str, AdjustmentResult]) -> GraspSet:
    """A copy of ``grasps`` with the ``TERM_FEATURES`` columns appended (for colouring and tables;
    the poses stay the planner's)."""
    features = np.concatenate([grasps.features, term_columns(grasps.keys, results).astype(np.float32)], axis=1)
    return replace(grasps, features=features, feature_names=(*grasps.feature_names, *TERM_FEATURES))


class AdjustStage:
    """Seed 004's adjustment of the best candidates, on the scene's cloud.

    Args:
        search: ``local`` or ``global``.
        gripper: the two-finger gripper (the Panda hand by default: the one the sim runs).
        config: settings; its ``search`` is replaced by ``search``.
        limit: adjust the ``limit`` best candidates by score (None: all).

    After :meth:`apply`, ``results`` maps each adjusted key to its ``AdjustmentResult``.
    """

    def __init__(
        self,
        search: str = "local",
        gripper: GripperSpec | None = None,
        config: AdjustConfig | None = None,
        limit: int | None = DEFAULT_LIMIT,
    ):
        base = AdjustConfig() if config is None else config
        self.config = replace(base, search=search)
        self.gripper = GripperSpec.panda() if gripper is None else gripper
        if limit is not None and limit < 1:
            raise ValueError(f"AdjustStage.limit: expected None or >= 1, got {limit}")
        self.limit = limit
        self.name = f"adjust_{self.config.search}"
        self.results: dict[str, AdjustmentResult] = {}

    def adjust(self, scene: Scene, grasps: GraspSet) -> tuple[GraspSet, dict[str, AdjustmentResult]]:
        """The adjusted set and the result of each adjusted key (pure; ``apply`` keeps the results)."""
        if grasps.kind != "two_finger":
            raise ValueError(f"GraspSet.kind: adjustment needs two_finger grasps, got {grasps.kind!r}")
        order = grasps.order()
        chosen = order if self.limit is None else order[: self.limit]
        if len(chosen) == 0:
            return grasps, {}
        try:
            cloud = prepare_cloud(scene.points_world(), scene.table_z, self.config, f"scene {scene.name!r}")
        except EmptyCloudError:
            results = {
                str(grasps.keys[i]): adjust_grasp(
                    np.zeros((0, 3)), scene.table_z, grasps.T_world_grasp[i], float(grasps.width[i]),
                    self.gripper, self.config, f"scene {scene.name!r}",
                )
                for i in chosen
            }
            return grasps, results
        model = box_model(self.gripper, self.config.box_model)
        results = {
            str(grasps.keys[i]): adjust_on_cloud(
                cloud, grasps.T_world_grasp[i], float(grasps.width[i]), self.gripper, self.config, model
            )
            for i in chosen
        }
        poses = [results[str(grasps.keys[i])].T_adjusted for i in chosen]
        widths = [results[str(grasps.keys[i])].width for i in chosen]
        return with_poses(grasps, chosen, poses, widths), results

    def apply(self, scene: Scene, grasps: GraspSet, seed: int = 0) -> GraspSet:
        """The adjusted candidates, same keys and order (``seed`` is unused: the search is deterministic)."""
        adjusted, self.results = self.adjust(scene, grasps)
        return adjusted


def adjust_local(**options: object) -> AdjustStage:
    """Factory of the registered ``adjust_local`` stage."""
    return AdjustStage(search="local", **options)  # type: ignore[arg-type]


def adjust_global(**options: object) -> AdjustStage:
    """Factory of the registered ``adjust_global`` stage."""
    return AdjustStage(search="global", **options)  # type: ignore[arg-type]
