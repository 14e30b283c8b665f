"""The centre-point planner (seed 003 §3.3): one grasp at each segment's centre, posed by a plane normal.

Seed 003 grasps an annulus at its centre point with a jaw that spreads inside it, and takes
the gripper's attitude from the normal of the plane through three 3D points picked from
four regions of the object's instance mask (its Formulas 2–4: n ⊥ AB, n ⊥ AC, i.e.
n ∝ AB × AC, and the plane n·p + D = 0). Here, for any object:

1. **Segments** are the scene's segmentation ids, or, without a segmentation, DBSCAN
   clusters of the points above the table (clusters under ``min_segment_points`` are
   fragments, e.g. a wall seen edge-on, and dropped).
2. **Centre**: the median of the segment's 3D points.
3. **Regions**: the segment's points split into four quadrants about the centre by its two
   principal axes in the table plane; each region's representative is its median point.
   The three best-filled regions give A, B, C; ``n = AB × AC`` turned to face up.
4. **Pose**: the approach is −n; the fingers close along the segment's narrow axis in the
   plane (the seed's jaw opens across the annulus; for other shapes that is the narrow
   axis); the origin is the centre on the plane, pushed ``grasp_depth`` into the object;
   the width (the finger opening) is the segment's extent along the narrow axis plus
   ``width_clearance``.
5. **Marked, not executed** (the seed pushes such objects over and looks again): a plane
   tilted more than ``max_tilt`` from the table, or a segment whose visible height is more
   than ``max_aspect`` times its narrow horizontal extent (``standing``: a tape
   roll on its rim shows the camera a curved rim whose three region points make a plane
   only ~30° off the table, so the tilt alone misses it), fewer than
   ``min_segment_points`` points or a region with fewer than ``min_region_points``
   (``too_small``), three collinear region points (``no_plane``), or a narrow extent over
   the gripper's opening (``too_wide``). Their prefilter is ``Prefilter.NOT_GRASPABLE``,
   their quality 0; the ``status`` feature names the reason (:data:`STATUSES`).

Keys are ``centre:<u>,<v>``, the pixel of the segment's centre: a pure function of the scene.
``contacts_world`` holds four points per candidate: the centre and A, B, C (for drawing).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.grasps import GraspSet, GripperSpec, Prefilter
from core.planners.base import Progress
from core.scene import Scene, world_to_pixels

KEY_PREFIX = "centre"
STATUSES: tuple[str, ...] = ("ok", "standing", "too_small", "no_plane", "too_wide")
STATUS_MEANINGS: dict[str, str] = {
    "ok": "graspable at its centre",
    "standing": "the plane through the three points is tilted too far from the table, or the segment is taller than it is wide (standing object)",
    "too_small": "the segment has too few points for four regions",
    "no_plane": "the three region points are (nearly) collinear",
    "too_wide": "the segment's narrow extent is wider than the gripper opens",
}
FEATURE_NAMES: tuple[str, ...] = (
    "tilt_deg", "width", "height_above_table", "segment_points", "region_points_min", "status",
)
N_CONTACTS = 4  # centre, A, B, C
_COLLINEAR = 1e-9  # m², |AB × AC| below this: no plane


@dataclass(frozen=True)
class CentrePointConfig:
    """Settings of the centre-point planner (metres, degrees).

    Attributes:
        gripper: the two-finger gripper (its max width limits the opening).
        table_margin: points less than this above the table are the table (segmentation-free
            segments and the heights), m.
        dbscan_eps: DBSCAN neighbourhood radius when the scene has no segmentation, m.
        dbscan_min_samples: DBSCAN core-point count.
        cluster_voxel: points are thinned to one per voxel of this side before DBSCAN, m.
        min_segment_points: a segment needs this many points (seed 003 takes 7 from each region).
        min_region_points: each of the three chosen regions needs this many points.
        max_tilt_deg: a plane tilted more than this from the table marks the object as standing
            (seed 003 §3.3.2 names "lying flat or standing"; 60° is our figure).
        max_aspect: a segment whose visible height (the spread of its points' z) is more than
            this times its narrow horizontal extent stands on end (ours: a 5 × 2 cm tape roll
            on its rim is about 2.3, lying 0.4; a lying box is at most about 1).
        top_quantile: the height is the spread between the ``1 − q`` and ``q`` quantiles of
            the points' z (robust to stray points).
        grasp_depth: the origin lies this far below the plane along the approach, m, but no
            lower than ``tip_clearance`` above the table.
        tip_clearance: the origin's least height above the table, m (the Panda's fingertips
            reach about 9 mm past the grasp origin; 12 mm keeps them off the table).
        width_quantile: the object's extent is twice this quantile of |offset| along the
            narrow axis (1 = the farthest point).
        width_clearance: the fingers open this much wider than the extent, m (the execution
            opens to exactly the grasp's width).
    """

    gripper: GripperSpec = field(default_factory=GripperSpec.panda)
    table_margin: float = 0.008
    dbscan_eps: float = 0.008
    dbscan_min_samples: int = 5
    cluster_voxel: float = 0.004
    min_segment_points: int = 30
    min_region_points: int = 7
    max_tilt_deg: float = 60.0
    max_aspect: float = 1.5
    top_quantile: float = 0.98
    grasp_depth: float = 0.02
    tip_clearance: float = 0.012
    width_quantile: float = 1.0
    width_clearance: float = 0.01

    def __post_init__(self) -> None:
        for name in ("table_margin", "dbscan_eps", "cluster_voxel", "grasp_depth", "tip_clearance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"CentrePointConfig.{name}: expected a positive number of metres, got {value!r}")
        for name in ("dbscan_min_samples", "min_segment_points", "min_region_points"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"CentrePointConfig.{name}: expected an integer >= 1, got {value!r}")
        if not (np.isfinite(self.max_aspect) and self.max_aspect > 0):
            raise ValueError(f"CentrePointConfig.max_aspect: expected a positive ratio, got {self.max_aspect!r}")
        if not 0 < self.top_quantile <= 1:
            raise ValueError(f"CentrePointConfig.top_quantile: expected (0, 1], got {self.top_quantile!r}")
        if not 0 < self.max_tilt_deg <= 90:
            raise ValueError(f"CentrePointConfig.max_tilt_deg: expected (0, 90], got {self.max_tilt_deg!r}")
        if not (np.isfinite(self.width_clearance) and self.width_clearance >= 0):
            raise ValueError(f"CentrePointConfig.width_clearance: expected >= 0 m, got {self.width_clearance!r}")
        if not 0 < self.width_quantile <= 1:
            raise ValueError(f"CentrePointConfig.width_quantile: expected (0, 1], got {self.width_quantile!r}")
        if self.gripper.kind != "two_finger":
            raise ValueError(f"CentrePointConfig.gripper: expected a two_finger gripper, got {self.gripper.kind!r}")


@dataclass(frozen=True)
class CentreGrasp:
    """One segment's centre-point grasp (before it joins a GraspSet).

    Attributes:
        status: one of :data:`STATUSES`.
        T_world_grasp: (4, 4) the grasp pose.
        width: opening at the contacts, m.
        centre: (3,) the centre point on the plane, m.
        region_points: (3, 3) A, B, C, m (NaN rows when a region was empty).
        normal: (3,) unit plane normal, facing up.
        tilt_deg: angle between the normal and world z, degrees.
        height: the centre's height above the table, m.
        n_points: the segment's points.
        region_min: points in the least-filled of the three chosen regions.
    """

    status: str
    T_world_grasp: npt.NDArray[np.float64]
    width: float
    centre: npt.NDArray[np.float64]
    region_points: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    tilt_deg: float
    height: float
    n_points: int
    region_min: int


def plane_normal(A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Unit normal of the plane through A, B, C (seed 003 Formulas 2–4: n ⊥ AB and n ⊥ AC), facing +z.

    Raises:
        ValueError: the points are (nearly) collinear.
    """
    A, B, C = (np.asarray(p, dtype=np.float64) for p in (A, B, C))
    n = np.cross(B - A, C - A)
    norm = float(np.linalg.norm(n))
    if norm < _COLLINEAR:
        raise ValueError("plane_normal: the three points are collinear")
    n = n / norm
    return -n if n[2] < 0 else n


def plane_offset(normal: npt.ArrayLike, point: npt.ArrayLike) -> float:
    """D of the plane n·p + D = 0 through ``point`` (seed 003 Formula 4)."""
    return -float(np.dot(normal, point))


def _principal_axes_xy(offsets: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(2, 2) the principal axes (rows, major first) of (N, 2) table-plane offsets."""
    covariance = offsets.T @ offsets / max(len(offsets), 1)
    _, vectors = np.linalg.eigh(covariance)
    return vectors[:, ::-1].T


def region_representatives(
    points: npt.NDArray[np.float64], centre: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Split a segment into four quadrants about its centre (principal axes in the table plane).

    Returns:
        (4, 3) each region's median point (NaN when empty) and (4,) its point count.
    """
    offsets = points[:, :2] - centre[:2]
    axes = _principal_axes_xy(offsets)
    along = offsets @ axes.T  # (N, 2)
    region = 2 * (along[:, 0] >= 0) + (along[:, 1] >= 0)
    medians = np.full((4, 3), np.nan)
    counts = np.bincount(region, minlength=4).astype(np.int64)
    for r in np.flatnonzero(counts):  # four regions, not a loop over points
        medians[r] = np.median(points[region == r], axis=0)
    return medians, counts


def _pose(centre: np.ndarray, normal: np.ndarray, narrow_axis: np.ndarray) -> np.ndarray:
    z = -normal
    y = narrow_axis - np.dot(narrow_axis, z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, centre
    return T


def standing_aspect(points: npt.NDArray[np.float64], top_quantile: float = 0.98) -> float:
    """A segment's visible height over its narrow horizontal extent (both m).

    The height is the spread of the (N, 3) points' z between the ``1 − top_quantile`` and
    ``top_quantile`` quantiles (its own, so an object lying on another is not taller for
    it); the narrow extent is the spread (max − min) of their table-plane offsets along
    the minor principal axis.
    """
    offsets = points[:, :2] - np.median(points[:, :2], axis=0)
    minor = _principal_axes_xy(offsets)[1]
    along = offsets @ minor
    narrow = float(along.max() - along.min())
    low, high = np.quantile(points[:, 2], [1.0 - top_quantile, top_quantile])
    return float(high - low) / max(narrow, 1e-6)


def centre_grasp(points: npt.NDArray[np.float64], table_z: float, config: CentrePointConfig) -> CentreGrasp:
    """The centre-point grasp of one segment's (N, 3) world points, m."""
    n_points = int(points.shape[0])
    centre = np.median(points, axis=0) if n_points else np.zeros(3)
    down = np.eye(4)
    down[:3, :3] = np.diag([1.0, -1.0, -1.0])
    down[:3, 3] = centre
    height = float(centre[2] - table_z)
    up = np.array([0.0, 0.0, 1.0])

    def marked(status: str, region_points: np.ndarray | None = None, region_min: int = 0, normal=up, tilt=0.0, T=down, width=0.0) -> CentreGrasp:
        rp = np.full((3, 3), np.nan) if region_points is None else region_points
        return CentreGrasp(status, T, float(width), centre, rp, np.asarray(normal, float), float(tilt), height, n_points, int(region_min))

    if n_points < config.min_segment_points:
        return marked("too_small")
    medians, counts = region_representatives(points, centre)
    chosen = np.argsort(-counts, kind="stable")[:3]
    region_points = medians[chosen]
    region_min = int(counts[chosen].min())
    if region_min < config.min_region_points:
        return marked("too_small", region_points, region_min)
    try:
        normal = plane_normal(*region_points)
    except ValueError:
        return marked("no_plane", region_points, region_min)
    tilt = float(np.degrees(np.arccos(np.clip(normal[2], -1.0, 1.0))))
    # The centre on the plane, then the narrow axis of the segment within the plane.
    on_plane = centre - np.dot(centre - region_points[0], normal) * normal
    offsets = points - on_plane
    in_plane = offsets - np.outer(offsets @ normal, normal)
    _, _, vt = np.linalg.svd(in_plane - in_plane.mean(axis=0), full_matrices=False)
    narrow = vt[1]  # the second principal direction in the plane (the first is the long axis)
    width = 2.0 * float(np.quantile(np.abs(in_plane @ narrow), config.width_quantile)) + config.width_clearance
    depth = min(config.grasp_depth, max(height - config.tip_clearance, 0.0))
    T = _pose(on_plane - depth * normal, normal, narrow)
    if tilt > config.max_tilt_deg or standing_aspect(points, config.top_quantile) > config.max_aspect:
        return marked("standing", region_points, region_min, normal, tilt, T, width)
    if width > config.gripper.max_width:
        return marked("too_wide", region_points, region_min, normal, tilt, T, width)
    width = float(np.clip(width, config.gripper.min_width, config.gripper.max_width))
    return CentreGrasp("ok", T, width, on_plane, region_points, normal, tilt, height, n_points, region_min)


def _segments_from_ids(scene: Scene, points: np.ndarray, pixels: np.ndarray) -> list[np.ndarray]:
    ids = scene.segmentation[pixels[:, 0], pixels[:, 1]]  # type: ignore[index]
    return [np.flatnonzero(ids == k) for k in np.unique(ids) if k > 0]


def _segments_by_dbscan(scene: Scene, points: np.ndarray, config: CentrePointConfig) -> list[np.ndarray]:
    from sklearn.cluster import DBSCAN

    above = np.flatnonzero(points[:, 2] >= scene.table_z + config.table_margin)
    if above.size == 0:
        return []
    cells = np.floor(points[above] / config.cluster_voxel).astype(np.int64)
    _, first, inverse = np.unique(cells, axis=0, return_index=True, return_inverse=True)
    seeds = points[above][first]
    labels = DBSCAN(eps=config.dbscan_eps, min_samples=config.dbscan_min_samples).fit_predict(seeds)
    point_labels = labels[inverse.reshape(-1)]
    clusters = [above[point_labels == k] for k in range(int(labels.max()) + 1)]
    # Without ids, a cluster too small for four regions is a fragment (a wall seen edge-on), not an object.
    return [cluster for cluster in clusters if cluster.size >= config.min_segment_points]


def plan_centre_points(scene: Scene, config: CentrePointConfig | None = None) -> tuple[GraspSet, list[CentreGrasp]]:
    """One candidate per segment of ``scene`` (see the module docstring), and the per-segment details."""
    config = CentrePointConfig() if config is None else config
    points, pixels = scene.points_world(with_pixels=True)  # type: ignore[misc]
    if scene.segmentation is not None:
        segments = _segments_from_ids(scene, points, pixels)
    else:
        segments = _segments_by_dbscan(scene, points, config)
    above = points[:, 2] >= scene.table_z + config.table_margin
    details = [centre_grasp(points[index[above[index]]], scene.table_z, config) for index in segments]
    if not details:
        return GraspSet.empty(CentrePointPlanner.name, "two_finger", FEATURE_NAMES, N_CONTACTS), []
    contacts = np.stack([np.vstack([d.centre, d.region_points]) for d in details])  # (N, 4, 3)
    uv, _ = world_to_pixels(np.nan_to_num(contacts.reshape(-1, 3)), scene.K, scene.T_world_cam)
    contacts_px = uv.reshape(-1, N_CONTACTS, 2)
    height, width = scene.shape
    centre_px = np.stack([np.clip(np.rint(contacts_px[:, 0, 0]), 0, width - 1), np.clip(np.rint(contacts_px[:, 0, 1]), 0, height - 1)], axis=1).astype(int)
    keys = np.array([f"{KEY_PREFIX}:{u},{v}" for u, v in centre_px])
    ok = np.array([d.status == "ok" for d in details])
    quality = np.where(ok, np.cos(np.radians([d.tilt_deg for d in details])), 0.0)
    features = np.array(
        [[d.tilt_deg, d.width, d.height, d.n_points, d.region_min, STATUSES.index(d.status)] for d in details],
        dtype=np.float32,
    )
    grasps = GraspSet(
        planner=CentrePointPlanner.name, kind="two_finger", keys=keys,
        T_world_grasp=np.stack([d.T_world_grasp for d in details]), width=np.array([d.width for d in details]),
        contacts_world=contacts, contacts_px=contacts_px, features=features, feature_names=FEATURE_NAMES,
        quality=quality, scores=quality.copy(),
        prefilter=np.where(ok, Prefilter.OK, Prefilter.NOT_GRASPABLE).astype(np.int8),
    )
    return grasps, details


def status_of(grasps: GraspSet) -> list[str]:
    """The status name of each candidate of a centre-point set (from its ``status`` feature)."""
    column = grasps.feature_names.index("status")
    return [STATUSES[int(code)] for code in grasps.features[:, column]]


class CentrePointPlanner:
    """Seed 003's centre-point grasps behind the planner interface (``core.planners.base``).

    Args:
        config: a :class:`CentrePointConfig`; None = the defaults.
        gripper: shorthand for ``CentrePointConfig(gripper=...)``.
    """

    name = "centre_point"
    key_prefix = KEY_PREFIX
    kind = "two_finger"

    def __init__(self, config: CentrePointConfig | None = None, gripper: GripperSpec | None = None):
        if config is None:
            config = CentrePointConfig() if gripper is None else CentrePointConfig(gripper=gripper)
        self.config = config

    def plan(self, scene: Scene, seed: int = 0, progress: Progress | None = None) -> GraspSet:
        """One candidate per segment (``seed`` is unused: the planner is deterministic)."""
        if progress is not None:
            progress(0.0, "centre points: segments")
        grasps, _ = plan_centre_points(scene, self.config)
        if progress is not None:
            progress(1.0, f"centre points: {len(grasps)} segments")
        return grasps

    def features_for_keys(self, scene: Scene, keys: Sequence[str]) -> GraspSet:
        """Exactly the candidates with these keys, in this order (ValueError naming a missing key)."""
        grasps = self.plan(scene)
        return grasps.subset([grasps.index_of(str(key)) for key in keys])
