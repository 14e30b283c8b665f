"""The edge-pair planner of seed 001 (§3.3-3.4): top-down two-finger grasps on depth edges.

Pipeline: filter the depth (§3.3.1) → edge points (§3.3.2) → all unordered pairs,
with the removal rules applied chunk by chunk (wider than 100 mm, outside the
workspace, a contact too close to the table) → a seeded random sample of 10,000 →
the 42 features → top-down poses, each fitted to the executing hand
(:mod:`core.hand_fit`: depth, opening, the swept-volume check) → the clearance
extension features → the marking rules (too narrow, colliding; §3.6.1; approach
collision, issue 11) → a heuristic score until a ranker is trained.

``GraspSet.width`` is the fitted finger opening (FORMATS.md); the contacts' 3D
distance is the feature ``dist_3d_euclidean``. ``T_world_grasp`` is the TCP pose:
the contacts' midpoint moved ``grasp_depth`` along the approach.

Every pair's features depend only on the scene, the configuration and its two
contact pixels, never on the sampling seed or on which other pairs were sampled.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
import numpy.typing as npt

from core.candidates import (
    CandidateConfig,
    detect_edge_points,
    indexed_pair_keys,
    pair_chunks,
    pair_count,
    parse_pair_key,
    prefilter_codes,
    removal_codes,
    sample_indices,
    top_down_poses,
)
from core.depth import DepthFilterConfig, filter_depth
from core.features import (
    ContactTable,
    FeatureConfig,
    FeatureContext,
    contact_table,
    feature_index,
    feature_registry,
    heuristic_score,
    pair_features,
    prepare_context,
)
from core.features.angle import IMAGES, OPERATORS, line_angle, patch_histograms
from core.features.clearance import ALL_FEATURE_NAMES, clearance_features, clearance_registry
from core.features.discontinuity import line_pixels
from core.features.registry import FeatureInfo
from core.features.sphere import SPHERE_NAMES, sphere_centres
from core.grasps import GraspSet, GripperSpec, Prefilter
from core.hand_fit import fit_hand
from core.scene import Scene, cam_to_world, pixels_to_cam
from core.sweep import CloudIndex, SweepConfig
from core.threads import run_parts

logger = logging.getLogger(__name__)

PLANNER_NAME = "edge_pairs"
PARALLEL_MIN_PAIRS = 2_000  # below this, a thread costs more than the overlap gains
# Threads of the hand fit, beside the features' thread: the fit is the longer of the two, so
# in two parts it ends with the features and both cores stay busy to the end (issue 11).
FIT_WORKERS = 2
FEATURE_CHUNK_SIZE = 50_000  # pairs per feature chunk: line profiles are (chunk, samples) arrays
Progress = Callable[[float, str], None]
# Progress fractions at the end of each stage (for GUI progress bars).
PROGRESS_EDGES = 0.05
PROGRESS_PAIRS = 0.30
PROGRESS_DONE = 1.0

_COL_WIDTH = feature_index("dist_3d_euclidean")
_COL_HEIGHTS = [feature_index("height_c1"), feature_index("height_c2")]
_COL_SPHERES = [feature_index(name) for name in SPHERE_NAMES]


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the edge-pair planner needs, one dataclass per stage.

    Attributes:
        gripper: the gripper (PG-70 by default, seed 001 §3.4.3).
        depth: the depth filter (seed 001 §3.3.1); None uses the scene depth as is.
        candidates: edge detection, prefilter and sampling.
        features: feature extraction.
        sweep: the executing hand (the Panda) and the rules fitting it to each
            candidate; independent of ``gripper``, which the thesis features use.
    """

    gripper: GripperSpec = field(default_factory=GripperSpec)
    depth: DepthFilterConfig | None = field(default_factory=DepthFilterConfig)
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)

    def __post_init__(self) -> None:
        if self.gripper.kind != "two_finger":
            raise ValueError(f"PlannerConfig.gripper.kind: edge pairs need a two_finger gripper, got {self.gripper.kind!r}")
        if self.candidates.max_pair_width < self.gripper.max_width:
            raise ValueError(
                f"PlannerConfig.candidates.max_pair_width: {self.candidates.max_pair_width} m removes pairs "
                f"the gripper can still grasp (max_width {self.gripper.max_width} m)"
            )

    def registry(self) -> tuple[FeatureInfo, ...]:
        """The registry of every column the planner writes (the 42, then the clearance set)."""
        return feature_registry(self.gripper, self.features, self.candidates) + clearance_registry(self.sweep)


def _no_progress(fraction: float, message: str) -> None:
    del fraction, message


def filtered_depth(scene: Scene, config: PlannerConfig) -> npt.NDArray[np.float32]:
    """(H, W) float32 depth after the configured filter (NaN = invalid)."""
    if config.depth is None:
        return scene.depth
    return filter_depth(scene.depth, config.depth).depth


def _empty(config: PlannerConfig) -> GraspSet:
    return GraspSet.empty(PLANNER_NAME, config.gripper.kind, ALL_FEATURE_NAMES)


def scene_cloud(context: FeatureContext, stride: int) -> CloudIndex:
    """The scene's cloud (every ``stride``-th pixel each way, the table included) for the hand fit.

    Args:
        context: the prepared scene (filtered depth, intrinsics and camera pose).
        stride: pixel stride.
    """
    sub = np.asarray(context.depth, dtype=np.float64)[::stride, ::stride]
    rows, cols = np.nonzero(np.isfinite(sub) & (sub > 0))
    uv = np.stack([cols * stride, rows * stride], axis=1).astype(np.float64)
    return CloudIndex(cam_to_world(pixels_to_cam(uv, sub[rows, cols], context.K), context.T_world_cam))


def surviving_pairs(
    contacts: ContactTable,
    context: FeatureContext,
    config: CandidateConfig,
    progress: Progress = _no_progress,
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """All pairs (i < j) of the contact table that pass the removal rules, chunked.

    Removed: wider than ``max_pair_width``, centred outside the workspace, or with a
    contact less than ``min_contact_height`` above the table.

    Returns:
        (M,) int32 i and (M,) int32 j, in row-major pair order.
    """
    kept_i, kept_j = [], []
    total = max(pair_count(len(contacts)), 1)
    done = 0
    low = contacts.xyz[:, 2] - context.table_z < config.min_contact_height
    for i, j in pair_chunks(len(contacts), config.chunk_size):
        xyz1, xyz2 = contacts.xyz[i], contacts.xyz[j]
        width = np.linalg.norm(xyz2 - xyz1, axis=1)
        codes = removal_codes(width, 0.5 * (xyz1 + xyz2), context.robot_origin, config)
        codes[(codes == Prefilter.OK) & (low[i] | low[j])] = Prefilter.TOO_LOW
        keep = codes == Prefilter.OK
        kept_i.append(i[keep].astype(np.int32))
        kept_j.append(j[keep].astype(np.int32))
        done += i.shape[0]
        progress(PROGRESS_EDGES + (PROGRESS_PAIRS - PROGRESS_EDGES) * done / total, "prefiltering pairs")
    if not kept_i:
        return np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32)
    return np.concatenate(kept_i), np.concatenate(kept_j)


def side_by_side(first: Callable[[], Any], second: Callable[[], Any], parallel: bool = True) -> tuple[Any, Any]:
    """``(first(), second())``, on two threads side by side (this one among them; :func:`core.threads.run_parts`).

    The 42 features and the hand fit are independent and both spend most of their time in
    numpy and cKDTree code that releases the GIL, so on two cores they overlap (the fit
    splits itself across ``FIT_WORKERS`` threads too). The results
    are the same as running them one after the other. An exception in either is raised here,
    once both have ended.
    """
    threads = 2 if parallel and (os.cpu_count() or 1) >= 2 else 1
    first_value, second_value = run_parts([first, second], threads=threads)
    return first_value, second_value


def _features_and_keys(
    context: FeatureContext, contacts: ContactTable, i: npt.NDArray[np.intp], j: npt.NDArray[np.intp],
    gripper: GripperSpec,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.str_]]:
    """(N, 42) features and (N,) keys of the pairs (i, j): the work of the features' thread."""
    return pair_features(context, contacts, i, j, gripper), indexed_pair_keys(contacts.px, i, j)


def grasps_for_pairs(
    context: FeatureContext,
    contacts: ContactTable,
    i: npt.NDArray[np.integer],
    j: npt.NDArray[np.integer],
    config: PlannerConfig,
    cloud: CloudIndex | None = None,
    progress: Progress = _no_progress,
    start: float = PROGRESS_PAIRS,
) -> GraspSet:
    """Features, hand fit, prefilter codes, poses, keys and heuristic scores of the pairs (i, j), chunked.

    Args:
        context: the prepared scene.
        contacts: the contact table the indices refer to.
        i, j: (N,) contact indices of the pairs.
        config: planner settings.
        cloud: the scene cloud the hand's approach is checked against; None builds it
            (:func:`scene_cloud`).
        progress: progress callback.
        start: progress fraction at the start.
    """
    if i.shape[0] == 0:
        return _empty(config)
    if cloud is None:
        cloud = scene_cloud(context, config.sweep.cloud_stride)
    parts = []
    n = i.shape[0]
    for begin in range(0, n, FEATURE_CHUNK_SIZE):
        ci = np.asarray(i[begin : begin + FEATURE_CHUNK_SIZE], dtype=np.intp)
        cj = np.asarray(j[begin : begin + FEATURE_CHUNK_SIZE], dtype=np.intp)
        xyz1, xyz2 = contacts.xyz[ci], contacts.xyz[cj]
        contacts_world = np.stack([xyz1, xyz2], axis=1)
        parallel = ci.shape[0] >= PARALLEL_MIN_PAIRS
        (features, keys), fit = side_by_side(
            partial(_features_and_keys, context, contacts, ci, cj, config.gripper),
            partial(
                fit_hand, cloud, top_down_poses(xyz1, xyz2), contacts_world, context.table_z, config.sweep,
                workers=FIT_WORKERS if parallel else 1,
            ),
            parallel=parallel,
        )
        codes = prefilter_codes(
            features[:, _COL_WIDTH], features[:, _COL_HEIGHTS], features[:, _COL_SPHERES], 0.5 * (xyz1 + xyz2),
            context.robot_origin, config.candidates, approach_collision=fit.collides,
        )
        stored = np.concatenate([features, clearance_features(fit)], axis=1).astype(np.float32)
        score = heuristic_score(stored, ALL_FEATURE_NAMES)  # reproducible from the stored features
        parts.append(
            GraspSet(
                planner=PLANNER_NAME,
                kind=config.gripper.kind,
                keys=keys,
                T_world_grasp=fit.T_world_grasp,
                width=fit.opening,
                contacts_world=contacts_world,
                contacts_px=np.stack([contacts.px[ci], contacts.px[cj]], axis=1).astype(np.int32),
                features=stored,
                feature_names=ALL_FEATURE_NAMES,
                quality=score,
                scores=score.copy(),
                prefilter=codes,
            )
        )
        progress(start + (PROGRESS_DONE - start) * min(begin + FEATURE_CHUNK_SIZE, n) / n, "computing features")
    return GraspSet.concat(parts)


def plan(
    scene: Scene,
    config: PlannerConfig | None = None,
    seed: int = 0,
    progress: Progress | None = None,
) -> GraspSet:
    """Plan top-down two-finger grasps on a scene's depth edges.

    Args:
        scene: the RGB-D scene.
        config: planner settings (the seed's figures by default).
        seed: seed of the random pair sample.
        progress: optional ``callable(fraction in [0, 1], message)``.

    Returns:
        The candidates, in pair order (use ``GraspSet.order()`` for rank order), with
        ``quality`` = ``scores`` = the heuristic score. Empty, with a warning logged,
        when the scene has no valid depth or fewer than two edge points.
    """
    config = config or PlannerConfig()
    report = progress or _no_progress
    report(0.0, "filtering depth")
    depth = filtered_depth(scene, config)
    if not np.isfinite(depth).any():
        logger.warning("scene %r: no valid depth; no grasp candidates", scene.name)
        report(PROGRESS_DONE, "no valid depth")
        return _empty(config)
    edge_px = detect_edge_points(depth, scene.rgb, config.candidates)
    report(PROGRESS_EDGES, f"{len(edge_px)} edge points")
    if len(edge_px) < 2:
        logger.warning("scene %r: %d edge points; no grasp candidates", scene.name, len(edge_px))
        report(PROGRESS_DONE, "no edge points")
        return _empty(config)
    context = prepare_context(scene, depth, config.features)
    contacts = contact_table(context, edge_px)
    i, j = surviving_pairs(contacts, context, config.candidates, report)
    chosen = sample_indices(i.shape[0], config.candidates.sample_size, seed)
    if chosen.size == 0:
        logger.warning("scene %r: every pair was removed by the prefilter", scene.name)
    grasps = grasps_for_pairs(context, contacts, i[chosen], j[chosen], config, progress=report)
    report(PROGRESS_DONE, f"{len(grasps)} candidates")
    return grasps


def _key_pixels(context: FeatureContext, keys: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    height, width = context.shape
    px1 = np.zeros((len(keys), 2), dtype=np.int64)
    px2 = np.zeros((len(keys), 2), dtype=np.int64)
    for n, key in enumerate(keys):
        pair = parse_pair_key(key)
        for u, v in pair:
            if not (0 <= u < width and 0 <= v < height):
                raise ValueError(f"key {key!r}: pixel ({u}, {v}) is outside the {width}x{height} image")
            if not np.isfinite(context.depth[v, u]):
                raise ValueError(f"key {key!r}: pixel ({u}, {v}) has no valid filtered depth")
        px1[n], px2[n] = pair
    return px1, px2


def features_for_keys(
    scene: Scene,
    keys: Sequence[str],
    config: PlannerConfig | None = None,
    context: FeatureContext | None = None,
) -> GraspSet:
    """Recompute the candidates with exactly these keys, in this order.

    Any pair of pixels with valid filtered depth is accepted, edge point or not.
    Prefilter codes include the removal codes (``TOO_WIDE``, ``OUTSIDE_WORKSPACE``,
    ``TOO_LOW``) because nothing is removed here.

    Args:
        scene: the scene the keys refer to.
        keys: (N,) pair keys ``edge:u1,v1:u2,v2``.
        config: planner settings; must match those of the run that made the keys.
        context: a prepared context of this scene and config, to skip re-preparing.

    Raises:
        ValueError: a key is malformed, not canonical, outside the image or on an
            invalid depth pixel (the message names the key).
    """
    config = config or PlannerConfig()
    keys = [str(k) for k in keys]
    if context is None:
        context = prepare_context(scene, filtered_depth(scene, config), config.features)
    px1, px2 = _key_pixels(context, keys)
    if not keys:
        return _empty(config)
    unique, inverse = np.unique(np.concatenate([px1, px2]), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    contacts = contact_table(context, unique)
    i, j = inverse[: len(keys)], inverse[len(keys) :]
    return grasps_for_pairs(context, contacts, i, j, config)


# --------------------------------------------------------------------------- explain


def _patch(image: npt.NDArray[np.float64], u: int, v: int, size: int) -> npt.NDArray[np.float64]:
    height, width = image.shape
    offsets = np.arange(size) - size // 2
    rows, cols = v + offsets[:, None], u + offsets[None, :]
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    values = image[np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)]
    return np.where(inside, values, np.nan)


def explain(
    scene: Scene,
    grasps: GraspSet | None,
    key: str,
    config: PlannerConfig | None = None,
    context: FeatureContext | None = None,
) -> dict[str, Any]:
    """Everything an inspector shows for one candidate.

    The candidate is recomputed from its key (so it need not be in ``grasps``); when
    it is in ``grasps`` its stored score is reported too.

    Returns:
        A dict with:
        ``key``, ``contacts_px`` (2, 2) int (u, v), ``contacts_world`` (2, 3) m,
        ``width`` m, ``T_world_grasp`` (4, 4), ``prefilter`` (code name), ``score``;
        ``line_angle_deg``; ``patches[image]`` (2, P, P) image values around c1, c2
        (NaN outside the image); ``histograms[image][operator]`` (2, bins) weights;
        ``peaks[image][operator]`` with ``bins`` (2, 2) int (-1 = none) and
        ``angles_deg`` (2, 2) (NaN = none); ``profiles[image]`` with ``u``, ``v``,
        ``values`` (S,), ``jump_indices`` (indices s where |values[s+1] - values[s]|
        exceeds ``threshold``); ``spheres`` with ``names``, ``centres`` (3, 3) m,
        ``radius`` m, ``counts`` (3,); ``features``: 42 dicts (name, group, unit,
        meaning, interpretable, value, rating, green, yellow, choice).
    """
    config = config or PlannerConfig()
    if context is None:
        context = prepare_context(scene, filtered_depth(scene, config), config.features)
    single = features_for_keys(scene, [key], config, context=context)
    features_config = context.config
    px = single.contacts_px[0].astype(np.int64)
    xyz = single.contacts_world[0]
    score = float(single.scores[0])
    if grasps is not None and key in set(grasps.keys.tolist()):
        score = float(grasps.scores[grasps.index_of(key)])

    patches, histograms, peaks, profiles = {}, {}, {}, {}
    contacts = contact_table(context, px)
    for a, image_name in enumerate(IMAGES):
        image = context.image(image_name)
        patches[image_name] = np.stack([_patch(image, int(u), int(v), features_config.patch_size) for u, v in px])
        histograms[image_name] = {}
        peaks[image_name] = {}
        for b, operator in enumerate(OPERATORS):
            histograms[image_name][operator] = patch_histograms(
                context.gradients[(image_name, operator)], px, features_config
            )
            angles = contacts.peaks[a, b]
            bins = np.where(np.isnan(angles), -1, np.floor(np.nan_to_num(angles) / features_config.bin_width))
            peaks[image_name][operator] = {"bins": bins.astype(np.int64), "angles_deg": angles}
        cols, rows = line_pixels(px[:1], px[1:], features_config.line_samples)
        values = image[rows[0], cols[0]]
        threshold = (
            features_config.depth_jump_threshold if image_name == "depth" else features_config.intensity_jump_threshold
        )
        profiles[image_name] = {
            "u": cols[0],
            "v": rows[0],
            "values": values,
            "threshold": threshold,
            "jump_indices": np.flatnonzero(np.abs(np.diff(values)) > threshold),
        }
    centres = sphere_centres(xyz[None, 0], xyz[None, 1], features_config.sphere_offset, config.gripper.finger_depth)[0]
    values = single.features[0].astype(np.float64)
    registry = config.registry()
    return {
        "key": key,
        "contacts_px": px,
        "contacts_world": xyz,
        "width": float(single.width[0]),
        "T_world_grasp": single.T_world_grasp[0],
        "prefilter": Prefilter(int(single.prefilter[0])).name,
        "score": score,
        "line_angle_deg": float(line_angle(px[:1], px[1:])[0]),
        "patches": patches,
        "histograms": histograms,
        "peaks": peaks,
        "profiles": profiles,
        "spheres": {
            "names": SPHERE_NAMES,
            "centres": centres,
            "radius": features_config.sphere_radius,
            "counts": values[_COL_SPHERES],
        },
        "features": [
            {
                "name": info.name,
                "group": info.group,
                "unit": info.unit,
                "meaning": info.meaning,
                "interpretable": info.interpretable,
                "value": float(value),
                "rating": info.rating(float(value)),
                "green": info.green,
                "yellow": info.yellow,
                "choice": info.choice,
            }
            for info, value in zip(registry, values)
        ],
    }


def to_jsonable(value: Any) -> Any:
    """Numpy arrays and scalars -> lists and floats; NaN and inf -> None (valid JSON)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
