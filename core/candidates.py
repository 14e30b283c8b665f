"""Edge-point contact pairs (seed 001 §3.3.2, §3.6.1): detection, pairing, prefilter, sampling, keys.

Contacts are edge points of the filtered depth map (optionally also of the
intensity image). Every unordered pair of edge points is a candidate. A cheap
vectorised prefilter removes pairs wider than 100 mm, centred outside the
workspace or with a contact less than 15 mm above the table; a seeded random
sample keeps 10,000 of the rest, and the features then mark the too narrow and
colliding ones, and the hand fit those whose approach meets the cloud (kept for
labeling and ranking).

A pair's key is a pure function of its canonically ordered contact pixels:
``edge:u1,v1:u2,v2`` with (u1, v1) < (u2, v2) lexicographically (u = column, v = row).
Contact 1 is always the smaller pixel, so c1/c2 features are well defined.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from core.grasps import Prefilter

# Our choice: depth steps (as a 3x3 Sobel response / 4, i.e. the step height for an
# ideal edge) above which Canny marks an edge; stereo noise stays below 5 mm.
DEPTH_EDGE_LOW = 0.005  # m
DEPTH_EDGE_HIGH = 0.010  # m
DEPTH_EDGE_UNIT = 1e-4  # m per int16 gradient unit fed to Canny (0.1 mm)
SOBEL_STEP_GAIN = 4.0  # a 3x3 Sobel responds with 4 x the step height
# OpenCV's customary Canny thresholds on 8-bit grey levels.
INTENSITY_EDGE_LOW = 50.0
INTENSITY_EDGE_HIGH = 150.0
# Seed 001 §3.6.1: narrower than 15 mm is bad, wider than 100 mm is removed, a
# contact less than 15 mm above the table is bad.
NARROW_WIDTH = 0.015  # m
MAX_PAIR_WIDTH = 0.100  # m
MIN_CONTACT_HEIGHT = 0.015  # m
# Seed 001 §3.6.1 found its sphere threshold "by trial and error"; ours: a sphere
# holding more than 30 points (a few mm² of surface at 0.6 m) is a collision.
COLLISION_POINTS = 30
# Franka Panda reach (datasheet: 855 mm) around the robot base.
WORKSPACE_RADIUS = 0.855  # m
# Seed 001 §3.3.2: a random sample of 10,000 pairs.
SAMPLE_SIZE = 10_000
CHUNK_SIZE = 200_000  # pairs per vectorised chunk (bounds peak memory)
INT16_MAX = 32767

KEY_PREFIX = "edge"
_KEY_PATTERN = re.compile(r"^edge:(\d+),(\d+):(\d+),(\d+)$")


@dataclass(frozen=True)
class CandidateConfig:
    """Edge detection, prefilter and sampling of contact pairs.

    Attributes:
        depth_edge_low, depth_edge_high: Canny hysteresis thresholds on the depth
            step, m.
        intensity_edges: also take Canny edges of the intensity image.
        intensity_edge_low, intensity_edge_high: their thresholds, grey levels.
        snap_to_near_side: move an edge pixel on the far side of a depth step to the
            nearest-to-camera pixel within ``snap_radius`` (so contacts lie on the
            object, not on the table behind it).
        snap_radius: neighbourhood radius for the snap, px.
        border_margin: edge points closer than this to the image border are dropped, px.
        narrow_width: pairs narrower than this are marked TOO_NARROW, m.
        max_pair_width: pairs wider than this are removed, m.
        min_contact_height: a pair with a contact lower than this above the table is
            removed (TOO_LOW), m.
        collision_points: a sphere feature above this marks the pair COLLIDING.
        workspace_radius: pairs centred farther than this from the robot base are
            removed, m; None = no limit.
        sample_size: pairs kept by the seeded random sample; None = all.
        chunk_size: pairs per vectorised chunk.
    """

    depth_edge_low: float = DEPTH_EDGE_LOW
    depth_edge_high: float = DEPTH_EDGE_HIGH
    intensity_edges: bool = False
    intensity_edge_low: float = INTENSITY_EDGE_LOW
    intensity_edge_high: float = INTENSITY_EDGE_HIGH
    snap_to_near_side: bool = True
    snap_radius: int = 1
    border_margin: int = 1
    narrow_width: float = NARROW_WIDTH
    max_pair_width: float = MAX_PAIR_WIDTH
    min_contact_height: float = MIN_CONTACT_HEIGHT
    collision_points: int = COLLISION_POINTS
    workspace_radius: float | None = WORKSPACE_RADIUS
    sample_size: int | None = SAMPLE_SIZE
    chunk_size: int = CHUNK_SIZE

    def __post_init__(self) -> None:
        if not 0 < self.depth_edge_low <= self.depth_edge_high:
            raise ValueError(
                "CandidateConfig.depth_edge_low: expected 0 < depth_edge_low <= depth_edge_high, "
                f"got {self.depth_edge_low} and {self.depth_edge_high}"
            )
        if self.depth_edge_high / DEPTH_EDGE_UNIT > INT16_MAX:
            raise ValueError(f"CandidateConfig.depth_edge_high: above {INT16_MAX * DEPTH_EDGE_UNIT} m")
        if not 0 < self.intensity_edge_low <= self.intensity_edge_high:
            raise ValueError(
                "CandidateConfig.intensity_edge_low: expected 0 < intensity_edge_low <= "
                f"intensity_edge_high, got {self.intensity_edge_low} and {self.intensity_edge_high}"
            )
        if self.snap_radius < 0 or self.border_margin < 0:
            raise ValueError("CandidateConfig.snap_radius: snap_radius and border_margin must be >= 0")
        if not 0 <= self.narrow_width < self.max_pair_width:
            raise ValueError(
                "CandidateConfig.narrow_width: expected 0 <= narrow_width < max_pair_width, "
                f"got {self.narrow_width} and {self.max_pair_width}"
            )
        if not np.isfinite(self.min_contact_height):
            raise ValueError("CandidateConfig.min_contact_height: expected a finite number")
        if self.collision_points < 0:
            raise ValueError(f"CandidateConfig.collision_points: expected >= 0, got {self.collision_points}")
        if self.workspace_radius is not None and not self.workspace_radius > 0:
            raise ValueError(
                f"CandidateConfig.workspace_radius: expected > 0 or None, got {self.workspace_radius}"
            )
        if self.sample_size is not None and self.sample_size < 1:
            raise ValueError(f"CandidateConfig.sample_size: expected >= 1 or None, got {self.sample_size}")
        if self.chunk_size < 1:
            raise ValueError(f"CandidateConfig.chunk_size: expected >= 1, got {self.chunk_size}")


# --------------------------------------------------------------------------- edge points


def _depth_edges(depth_filled: npt.NDArray[np.float64], config: CandidateConfig) -> npt.NDArray[np.bool_]:
    scale = 1.0 / (SOBEL_STEP_GAIN * DEPTH_EDGE_UNIT)
    dx = cv2.Sobel(depth_filled, cv2.CV_64F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE) * scale
    dy = cv2.Sobel(depth_filled, cv2.CV_64F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE) * scale
    dx16 = np.clip(np.rint(dx), -INT16_MAX, INT16_MAX).astype(np.int16)
    dy16 = np.clip(np.rint(dy), -INT16_MAX, INT16_MAX).astype(np.int16)
    edges = cv2.Canny(
        dx16,
        dy16,
        config.depth_edge_low / DEPTH_EDGE_UNIT,
        config.depth_edge_high / DEPTH_EDGE_UNIT,
        L2gradient=True,
    )
    return edges > 0


def _snap_to_near_side(
    rows: npt.NDArray[np.intp], cols: npt.NDArray[np.intp], depth_filled: npt.NDArray[np.float64], config: CandidateConfig
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    height, width = depth_filled.shape
    r = config.snap_radius
    offsets = np.array([(dv, du) for dv in range(-r, r + 1) for du in range(-r, r + 1)])
    nb_rows = np.clip(rows[:, None] + offsets[None, :, 0], 0, height - 1)
    nb_cols = np.clip(cols[:, None] + offsets[None, :, 1], 0, width - 1)
    nb_depth = depth_filled[nb_rows, nb_cols]
    best = np.argmin(nb_depth, axis=1)
    index = np.arange(rows.shape[0])
    # Only pixels on the far side of a real step move; flat-surface edges stay put.
    move = nb_depth[index, best] < depth_filled[rows, cols] - config.depth_edge_low
    return np.where(move, nb_rows[index, best], rows), np.where(move, nb_cols[index, best], cols)


def detect_edge_points(
    depth: npt.NDArray[np.floating],
    rgb: npt.NDArray[np.uint8] | None = None,
    config: CandidateConfig | None = None,
) -> npt.NDArray[np.int64]:
    """Edge points of a filtered depth map (and optionally of the intensity image).

    Args:
        depth: (H, W) filtered depth, m; NaN = invalid.
        rgb: (H, W, 3) uint8, needed when ``config.intensity_edges``.
        config: thresholds.

    Returns:
        (P, 2) int64 unique pixels (u = column, v = row) with valid depth, sorted
        lexicographically by (u, v).
    """
    from core.features.context import fill_far

    config = config or CandidateConfig()
    depth = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    if not valid.any():
        return np.zeros((0, 2), dtype=np.int64)
    depth_filled = fill_far(np.where(valid, depth, np.nan))
    edges = _depth_edges(depth_filled, config)
    if config.intensity_edges:
        if rgb is None:
            raise ValueError("CandidateConfig.intensity_edges: needs the scene's rgb image")
        grey = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
        edges |= cv2.Canny(grey, config.intensity_edge_low, config.intensity_edge_high) > 0
    rows, cols = np.nonzero(edges)
    if config.snap_to_near_side and rows.size:
        rows, cols = _snap_to_near_side(rows, cols, depth_filled, config)
    height, width = depth.shape
    m = config.border_margin
    keep = valid[rows, cols] & (rows >= m) & (rows < height - m) & (cols >= m) & (cols < width - m)
    linear = np.unique(cols[keep].astype(np.int64) * height + rows[keep])
    return np.stack([linear // height, linear % height], axis=1)


# --------------------------------------------------------------------------- pairs and keys


def pair_count(n_points: int) -> int:
    """Number of unordered pairs of n points (seed eq. 1: n (n - 1) / 2)."""
    return n_points * (n_points - 1) // 2


def pair_chunks(n_points: int, chunk_size: int = CHUNK_SIZE) -> Iterator[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]]:
    """All unordered pairs (i < j) of n points, in row-major order, in chunks.

    Yields:
        (M,) int64 i and (M,) int64 j, with M about ``chunk_size`` (whole rows of
        the pair triangle; a single row may exceed it).
    """
    start = 0
    while start < n_points - 1:
        stop, count = start, 0
        while stop < n_points - 1 and (count == 0 or count + (n_points - 1 - stop) <= chunk_size):
            count += n_points - 1 - stop
            stop += 1
        rows = np.arange(start, stop, dtype=np.int64)
        lengths = n_points - 1 - rows
        i = np.repeat(rows, lengths)
        first = np.repeat(np.cumsum(lengths) - lengths, lengths)
        j = np.arange(count, dtype=np.int64) - first + i + 1
        yield i, j
        start = stop


def pair_keys(px1: npt.NDArray[np.integer], px2: npt.NDArray[np.integer]) -> npt.NDArray[np.str_]:
    """(N,) keys ``edge:u1,v1:u2,v2`` of canonically ordered (N, 2) pixel pairs."""
    return np.array(
        [f"{KEY_PREFIX}:{a},{b}:{c},{d}" for (a, b), (c, d) in zip(px1.tolist(), px2.tolist())],
        dtype=str,
    ).reshape(-1)


def indexed_pair_keys(
    px: npt.NDArray[np.integer], i: npt.NDArray[np.integer], j: npt.NDArray[np.integer]
) -> npt.NDArray[np.str_]:
    """(N,) keys of the pairs (px[i], px[j]); the same strings as :func:`pair_keys`, faster.

    Each contact's ``u,v`` text is formatted once, then pairs only concatenate.
    """
    if len(i) == 0:
        return np.zeros(0, dtype="<U1")
    labels = np.array([f"{u},{v}" for u, v in np.asarray(px).tolist()], dtype=object)
    keys = (KEY_PREFIX + ":") + labels[np.asarray(i)] + ":" + labels[np.asarray(j)]
    return keys.astype(str)


def canonical_order(
    px1: npt.NDArray[np.integer], px2: npt.NDArray[np.integer]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Swap each pair so that px1 < px2 lexicographically by (u, v)."""
    px1 = np.asarray(px1, dtype=np.int64)
    px2 = np.asarray(px2, dtype=np.int64)
    swap = (px1[:, 0] > px2[:, 0]) | ((px1[:, 0] == px2[:, 0]) & (px1[:, 1] > px2[:, 1]))
    return np.where(swap[:, None], px2, px1), np.where(swap[:, None], px1, px2)


def parse_pair_key(key: str) -> tuple[tuple[int, int], tuple[int, int]]:
    """``edge:u1,v1:u2,v2`` -> ((u1, v1), (u2, v2)); ValueError naming the key if malformed.

    The key must be canonical: (u1, v1) < (u2, v2) lexicographically.
    """
    match = _KEY_PATTERN.match(str(key))
    if match is None:
        raise ValueError(f"key {key!r}: expected 'edge:u1,v1:u2,v2' with integer pixels")
    u1, v1, u2, v2 = (int(g) for g in match.groups())
    if not (u1, v1) < (u2, v2):
        raise ValueError(f"key {key!r}: expected the contacts in canonical order (u1, v1) < (u2, v2)")
    return (u1, v1), (u2, v2)


# --------------------------------------------------------------------------- prefilter and sampling


def removal_codes(
    width: npt.NDArray[np.float64],
    centres: npt.NDArray[np.float64],
    robot_origin: npt.NDArray[np.float64],
    config: CandidateConfig,
    heights: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.int8]:
    """(N,) int8 codes of the removal rules: OUTSIDE_WORKSPACE, then TOO_WIDE, then TOO_LOW, else OK.

    Args:
        width: (N,) 3D contact distance, m (NaN counts as too wide).
        centres: (N, 3) grasp centres, m.
        robot_origin: (3,) robot base position, m.
        config: thresholds.
        heights: (N, 2) contact heights above the table, m; None skips the TOO_LOW rule
            (seed 001 §3.3.2: too low pairs are removed before the sample, issue 11).
    """
    codes = np.full(width.shape[0], Prefilter.OK, dtype=np.int8)
    if heights is not None:
        codes[(heights < config.min_contact_height).any(axis=1)] = Prefilter.TOO_LOW
    codes[~(width <= config.max_pair_width)] = Prefilter.TOO_WIDE
    if config.workspace_radius is not None:
        reach = np.linalg.norm(centres - robot_origin, axis=1)
        codes[~(reach <= config.workspace_radius)] = Prefilter.OUTSIDE_WORKSPACE
    return codes


def prefilter_codes(
    width: npt.NDArray[np.float64],
    heights: npt.NDArray[np.float64],
    sphere_counts: npt.NDArray[np.float64],
    centres: npt.NDArray[np.float64],
    robot_origin: npt.NDArray[np.float64],
    config: CandidateConfig,
    approach_collision: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.int8]:
    """(N,) int8 :class:`Prefilter` codes of seed 001 §3.6.1 and issue 11.

    One code per pair, the first rule that fires in this order: OUTSIDE_WORKSPACE,
    TOO_WIDE, TOO_LOW (all three removed by the planner before its sample),
    TOO_NARROW, COLLIDING, APPROACH_COLLISION, else OK.

    Args:
        width: (N,) 3D contact distance, m.
        heights: (N, 2) contact heights above the table, m.
        sphere_counts: (N, 3) sphere feature counts.
        centres: (N, 3) grasp centres, m.
        robot_origin: (3,) robot base position, m.
        config: thresholds.
        approach_collision: (N,) True where the swept hand meets cloud points
            (:mod:`core.hand_fit`); None = not checked.
    """
    codes = np.full(width.shape[0], Prefilter.OK, dtype=np.int8)
    if approach_collision is not None:
        codes[approach_collision] = Prefilter.APPROACH_COLLISION
    codes[(sphere_counts > config.collision_points).any(axis=1)] = Prefilter.COLLIDING
    codes[width < config.narrow_width] = Prefilter.TOO_NARROW
    removed = removal_codes(width, centres, robot_origin, config, heights)
    return np.where(removed != Prefilter.OK, removed, codes).astype(np.int8)


def sample_indices(n: int, sample_size: int | None, seed: int = 0) -> npt.NDArray[np.int64]:
    """A seeded random sample of ``sample_size`` of n indices, sorted; all when None or >= n."""
    if sample_size is None or sample_size >= n:
        return np.arange(n, dtype=np.int64)
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n, size=sample_size, replace=False)).astype(np.int64)


# --------------------------------------------------------------------------- pose


def top_down_poses(xyz1: npt.NDArray[np.float64], xyz2: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(N, 4, 4) top-down grasp poses of contact pairs (FORMATS.md grasp frame).

    The origin is the contacts' 3D midpoint, z = world -z (approach from above),
    y = the contact line c1 -> c2 projected on the horizontal plane and normalised
    (world +x when the contacts are vertically aligned), x = y × z.
    """
    n = xyz1.shape[0]
    y = xyz2 - xyz1
    y[:, 2] = 0.0
    norm = np.linalg.norm(y, axis=1, keepdims=True)
    degenerate = norm[:, 0] < np.finfo(np.float64).eps
    y = np.divide(y, norm, out=np.zeros_like(y), where=~degenerate[:, None])
    y[degenerate] = (1.0, 0.0, 0.0)
    z = np.broadcast_to(np.array([0.0, 0.0, -1.0]), (n, 3))
    x = np.cross(y, z)
    T = np.zeros((n, 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2] = x, y, z
    T[:, :3, 3] = 0.5 * (xyz1 + xyz2)
    T[:, 3, 3] = 1.0
    return T
