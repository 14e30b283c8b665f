"""The browser's Adjust view (seed 004): adjust the best candidates, and what the panel draws of it.

No viser here: :func:`adjust_keys` runs in a job thread (the scene's cloud) or in a sim
worker process (the hand camera, which needs pybullet), and returns plain records; the
panel (``app.panels.adjust``) draws them. The adjusted poses never replace the planner's:
the candidates stay as planned, the terms become colourable columns
(``core.planners.adjust.TERM_FEATURES``), and the selected candidate shows its adjusted
gripper, the view it was adjusted on, each term before and after, and the search path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from app.markup import md_text
from core.grasps import GraspSet, GripperSpec
from core.planners.adjust import (
    COST_TERM_MEANINGS,
    COST_TERMS,
    TERM_FEATURES,
    AdjustConfig,
    AdjustmentResult,
    EmptyCloudError,
    adjust_grasp,
    adjust_on_cloud,
    box_model,
    prepare_cloud,
    with_term_features,
)
from core.scene import Scene

ADJUST_MODES: tuple[str, ...] = ("off", "local", "global")
VIEW_SCENE = "scene cloud"
VIEW_HAND = "hand camera"
ADJUST_VIEWS: tuple[str, ...] = (VIEW_SCENE, VIEW_HAND)
ADJUST_LIMIT = 10  # the best candidates by score that are adjusted (AdjustStage's default)
HAND_CAMERA_PX = (320, 240)  # the seed's camera is 640 x 480; half keeps a click responsive
VIEW_SEED = 0  # seed of the hand camera's sensor noise


@dataclass(frozen=True)
class AdjustedRun:
    """The adjustment of one planner run's best candidates.

    Attributes:
        scene_name: the catalogue scene.
        search: ``local`` or ``global``.
        view: one of :data:`ADJUST_VIEWS`.
        results: key -> AdjustmentResult.
        clouds: key -> (M, 3) float32 world points the cost saw (table dropped, thinned), m.
    """

    scene_name: str
    search: str
    view: str
    results: dict[str, AdjustmentResult] = field(default_factory=dict)
    clouds: dict[str, npt.NDArray[np.float32]] = field(default_factory=dict)

    def matches(self, scene_name: str | None, search: str, view: str) -> bool:
        """Whether this run is the adjustment asked for."""
        return (self.scene_name, self.search, self.view) == (scene_name, search, view)


def best_keys(grasps: GraspSet, limit: int = ADJUST_LIMIT) -> list[int]:
    """Indices of the ``limit`` best candidates by score (the set's own order)."""
    return [int(i) for i in grasps.order()[:limit]]


def _no_points(reason_source: str, table_z: float, T: npt.NDArray[np.float64], width: float, config: AdjustConfig) -> AdjustmentResult:
    return adjust_grasp(np.zeros((0, 3)), table_z, T, width, GripperSpec.panda(), config, reason_source)


def adjust_keys(
    scene: Scene,
    keys: list[str],
    poses: npt.NDArray[np.float64],
    widths: npt.NDArray[np.float64],
    search: str,
    view: str,
    scene_dir: Path | None = None,
) -> tuple[dict[str, AdjustmentResult], dict[str, npt.NDArray[np.float32]]]:
    """Adjust each (key, pose, width) on the scene's cloud or on the hand camera's view at its pregrasp.

    Args:
        scene: the scene.
        keys: the candidates' keys.
        poses: (N, 4, 4) their ``T_world_grasp``.
        widths: (N,) their openings, m.
        search: ``local`` or ``global``.
        view: :data:`VIEW_SCENE` or :data:`VIEW_HAND` (builds a pybullet world: run it in a sim worker).
        scene_dir: the scene's folder, for the world's URDFs.

    Returns:
        (key -> result, key -> the points the cost saw). An empty view is a ``no_points``
        result with its reason, never an exception.
    """
    if view not in ADJUST_VIEWS:
        raise ValueError(f"View: expected one of {ADJUST_VIEWS}, got {view!r}")
    config = AdjustConfig(search=search)
    gripper = GripperSpec.panda()
    model = box_model(gripper, config.box_model)
    results: dict[str, AdjustmentResult] = {}
    clouds: dict[str, npt.NDArray[np.float32]] = {}
    if view == VIEW_SCENE:
        source = f"scene {scene.name!r}"
        try:
            cloud = prepare_cloud(scene.points_world(), scene.table_z, config, source)
        except EmptyCloudError:
            return {k: _no_points(source, scene.table_z, T, float(w), config) for k, T, w in zip(keys, poses, widths)}, {}
        points = cloud.points.astype(np.float32)
        for key, T, width in zip(keys, poses, widths):
            results[key] = adjust_on_cloud(cloud, T, float(width), gripper, config, model)
            clouds[key] = points
        return results, clouds
    from sim.bullet import stdout_to_stderr
    from sim.hand_camera import HandCameraConfig, pregrasp_pose, render_near_field
    from sim.world import build_world

    camera = HandCameraConfig(width=HAND_CAMERA_PX[0], height=HAND_CAMERA_PX[1])
    with stdout_to_stderr(), build_world(scene, scene_dir=scene_dir, source="auto") as world:
        for key, T, width in zip(keys, poses, widths):
            near = render_near_field(world, pregrasp_pose(T), camera, seed=VIEW_SEED)
            try:
                cloud = prepare_cloud(near.points_world, scene.table_z, config, "near-field view")
            except EmptyCloudError:
                results[key] = _no_points("near-field view", scene.table_z, T, float(width), config)
                continue
            results[key] = adjust_on_cloud(cloud, T, float(width), gripper, config, model)
            clouds[key] = cloud.points.astype(np.float32)
    return results, clouds


def colour_set(grasps: GraspSet, run: AdjustedRun | None) -> GraspSet:
    """The set the colours come from: the candidates with the adjustment's term columns when there is a run."""
    return grasps if run is None else with_term_features(grasps, run.results)


def term_options(run: AdjustedRun | None) -> tuple[str, ...]:
    """The colour-by options an adjustment adds."""
    return () if run is None else TERM_FEATURES


def _number(value: float) -> str:
    return "–" if not np.isfinite(value) else f"{value:.4g}"


def terms_table(result: AdjustmentResult, search: str, view: str, weights: tuple[float, ...] = AdjustConfig().weights) -> str:
    """Markdown: the status line, then each term's weight, value before and after, and weighted change."""
    shift_mm = 1000.0 * float(np.linalg.norm(result.T_adjusted[:3, 3] - result.T_initial[:3, 3]))
    relative = result.T_initial[:3, :3].T @ result.T_adjusted[:3, :3]
    turn_deg = float(np.degrees(np.arccos(np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0))))
    lines = [
        f"**{md_text(result.status)}** ({md_text(search)}, {md_text(view)}): {md_text(result.reason)}",
        f"moved {shift_mm:.1f} mm, turned {turn_deg:.1f}°, {result.evaluations} poses evaluated, "
        f"path of {len(result.path)} poses",
        "",
        "| term | weight | before | after | w·Δ |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, weight, before, after in zip(COST_TERMS, weights, result.terms_before, result.terms_after):
        delta = weight * (after - before)
        lines.append(f"| {md_text(name)} | {weight:g} | {_number(before)} | {_number(after)} | {_number(delta)} |")
    lines.append(f"| **cost** | | {_number(result.cost_before)} | {_number(result.cost_after)} | "
                 f"{_number(result.cost_after - result.cost_before)} |")
    return "\n".join(lines)


def term_meanings() -> str:
    """Markdown: one line per term (what it counts, its unit)."""
    return "\n".join(f"- `{name}`: {md_text(COST_TERM_MEANINGS[name])}" for name in COST_TERMS)


def box_edges(T_world_grasp: npt.NDArray[np.float64], names: tuple[str, ...] = ("palm", "finger_neg", "finger_pos", "target"),
              opening: float | None = None) -> npt.NDArray[np.float32]:
    """(12·B, 2, 3) float32 world line segments of the box model's boxes at a pose (seed 004 Fig. 5)."""
    model = box_model(GripperSpec.panda())
    if opening is not None and not np.isclose(opening, model.opening):
        from core.planners.adjust import BoxModelConfig

        model = box_model(GripperSpec.panda(), BoxModelConfig(opening=opening))
    segments = []
    for name in names:
        corners = model.corners(name)  # (8, 3), index = 4·ix + 2·iy + iz
        for a in range(8):
            for bit in (4, 2, 1):
                if not a & bit:
                    segments.append((corners[a], corners[a | bit]))
    local = np.asarray(segments, dtype=np.float64)  # (12·B, 2, 3)
    world = local @ T_world_grasp[:3, :3].T + T_world_grasp[:3, 3]
    return world.astype(np.float32)


def path_segments(result: AdjustmentResult) -> npt.NDArray[np.float32]:
    """(S−1, 2, 3) float32 line segments through the grasp origins of the search path (at least one, degenerate)."""
    origins = result.path[:, :3, 3]
    if origins.shape[0] < 2:
        origins = np.concatenate([origins, origins])
    return np.stack([origins[:-1], origins[1:]], axis=1).astype(np.float32)
