"""The hand's swept volume against the scene cloud: the approach check, and each grasp's opening and depth.

Hand model (the grasp frame of FORMATS.md: +z the approach, +y the closing
direction, origin the TCP). From a :class:`~core.grasps.GripperSpec`, at an
opening ``w`` (the gap between the finger pads):

- finger s (s = +1 on +y, s = -1 on -y): x in ±finger_width/2,
  s·y in [w/2, w/2 + finger_thickness], z in [tip_offset - finger_depth, tip_offset];
- palm: x in ±palm_x/2, y in ±palm_y/2,
  z in [tip_offset - finger_depth - palm_z, tip_offset - finger_depth].

The hand moves in a straight line from the pre-grasp pose (``pregrasp_distance``
back along grasp z) to the grasp pose, so each box sweeps into the same box with
its z lower bound lowered by ``pregrasp_distance``. A point is inside the swept
volume when it is inside any of the three swept boxes (boundaries included).

Points are gathered per candidate with a KD-tree (scipy ``cKDTree``): each
candidate's region of interest, a few boxes in its grasp frame, is cut into cells,
every cell is bounded by an axis-aligned world cube (a Chebyshev ball), and one
``sparse_distance_matrix`` call per cube size returns every (cell, point) pair at
once. The exact tests then run on those pairs in the grasp frame with numpy, for
all candidates together.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from core.grasps import GripperSpec

# sim.execute.ExecuteConfig.pregrasp_distance (issue 8: the pre-grasp is 10 cm back).
PREGRASP_DISTANCE = 0.10  # m
# Our choices, issue 11. A small margin between each contact and its finger pad at the
# narrowest opening; a gap kept between a finger and the nearest point outside it.
OPENING_MARGIN = 0.005  # m per side
FINGER_CLEARANCE = 0.002  # m
TABLE_MARGIN = 0.005  # m, fingertips at least this above the table
PAD_MARGIN = 0.002  # m, contacts at least this far inside the pad's ends
DEPTH_LEVELS = 3  # depths tried per candidate, deepest first
ENLARGE = 0.005  # m, the enlarged swept volume of the clearance count grows by this on every side
MARGIN_CAP = 0.010  # m, free margins are reported up to this
CLOUD_STRIDE = 4  # pixel stride of the checked cloud: 4 px is 3.2 mm at 0.6 m
# Gather cells (grasp frame): at most 32 mm a side around the fingers (a finger's path
# is about 30 mm wide), 60 mm around the palm. Yaw bins of 15° leave cells within 7.5°
# of axis-aligned in their bin's turned cloud.
FINGER_CELL = 0.032  # m
PALM_CELL = 0.060  # m
YAW_BINS = 6
RADIUS_BIN = 1.04  # cube sizes within this ratio share one tree query
TOLERANCE = 1e-9  # m


@dataclass(frozen=True)
class SweepConfig:
    """The executing hand and the rules that fit it to each candidate.

    Attributes:
        hand: the hand that executes the grasps (the Franka Panda of sim/robot.py);
            independent of the gripper the thesis features are computed for.
        pregrasp_distance: the straight approach's length back along grasp z, m.
        opening_margin: the narrowest opening is the contacts' width across the
            closing direction plus this on each side, m.
        finger_clearance: the opening leaves at least this between each finger's
            outer face and the nearest point outside it, m.
        table_margin: the fingertips stay at least this above the table, m.
        pad_margin: the contacts stay at least this far inside the pad's ends, m.
        depth_levels: depths tried between the shallowest and deepest allowed.
        enlarge: growth of the swept volume on every side for the near-miss count, m.
        margin_cap: free margins (features) are reported up to this, m.
        cloud_stride: pixel stride of the scene cloud the planner checks against.
    """

    hand: GripperSpec = field(default_factory=GripperSpec.panda)
    pregrasp_distance: float = PREGRASP_DISTANCE
    opening_margin: float = OPENING_MARGIN
    finger_clearance: float = FINGER_CLEARANCE
    table_margin: float = TABLE_MARGIN
    pad_margin: float = PAD_MARGIN
    depth_levels: int = DEPTH_LEVELS
    enlarge: float = ENLARGE
    margin_cap: float = MARGIN_CAP
    cloud_stride: int = CLOUD_STRIDE

    def __post_init__(self) -> None:
        if self.hand.kind != "two_finger":
            raise ValueError(f"SweepConfig.hand.kind: expected a two_finger hand, got {self.hand.kind!r}")
        for name in ("pregrasp_distance", "opening_margin", "finger_clearance", "table_margin", "pad_margin",
                     "enlarge", "margin_cap"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"SweepConfig.{name}: expected a finite number >= 0, got {value!r}")
        if self.depth_levels < 1:
            raise ValueError(f"SweepConfig.depth_levels: expected >= 1, got {self.depth_levels}")
        if self.cloud_stride < 1:
            raise ValueError(f"SweepConfig.cloud_stride: expected >= 1, got {self.cloud_stride}")
        if 2 * self.pad_margin >= self.hand.pad_length:
            raise ValueError(
                f"SweepConfig.pad_margin: {self.pad_margin} m at both ends leaves no pad "
                f"(pad_length {self.hand.pad_length} m)"
            )


# --------------------------------------------------------------------------- hand boxes


def hand_boxes(
    hand: GripperSpec, opening: npt.ArrayLike, pregrasp_distance: float = 0.0, enlarge: float = 0.0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The three swept boxes of the hand, in the grasp frame.

    Args:
        hand: the hand.
        opening: (N,) finger openings, m.
        pregrasp_distance: sweep length back along grasp z, m (0 = the hand at rest).
        enlarge: every box grows by this on every side, m.

    Returns:
        lo, hi: (N, 3, 3) box corners, m; box 0 is the +y finger, 1 the -y finger, 2 the palm.
    """
    opening = np.asarray(opening, dtype=np.float64).reshape(-1)
    n = opening.shape[0]
    half = 0.5 * opening
    palm_bottom = hand.tip_offset - hand.finger_depth
    px, py, pz = hand.palm_size
    lo = np.empty((n, 3, 3))
    hi = np.empty((n, 3, 3))
    fx = 0.5 * hand.finger_width
    lo[:, 0] = np.stack([np.full(n, -fx), half, np.full(n, palm_bottom)], axis=1)
    hi[:, 0] = np.stack([np.full(n, fx), half + hand.finger_thickness, np.full(n, hand.tip_offset)], axis=1)
    lo[:, 1] = np.stack([np.full(n, -fx), -half - hand.finger_thickness, np.full(n, palm_bottom)], axis=1)
    hi[:, 1] = np.stack([np.full(n, fx), -half, np.full(n, hand.tip_offset)], axis=1)
    lo[:, 2] = (-0.5 * px, -0.5 * py, palm_bottom - pz)
    hi[:, 2] = (0.5 * px, 0.5 * py, palm_bottom)
    lo[:, :, 2] -= pregrasp_distance
    return lo - enlarge, hi + enlarge


def palm_covers_fingers(hand: GripperSpec, max_opening: float) -> bool:
    """True when the palm's box spans the fingers' across the closing and the other
    direction at every opening up to ``max_opening`` (so a finger swept above the
    palm's underside stays inside the swept palm)."""
    px, py, _ = hand.palm_size
    return bool(px >= hand.finger_width and py >= max_opening + 2 * hand.finger_thickness)


# --------------------------------------------------------------------------- the cloud index


class CloudIndex:
    """A point cloud with its KD-trees, built once per scene and reused by every query.

    One tree per yaw bin: the cloud turned by ``-bin angle`` about world z, so that
    cells of grasp frames with about that yaw are nearly axis-aligned in it.

    Attributes:
        points: (M, 3) float64 world points, m.
        lo, hi: (3,) the cloud's bounding box, m.
    """

    def __init__(self, points: npt.ArrayLike, yaw_bins: int = YAW_BINS) -> None:
        self.points = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        if self.points.shape[0]:
            self.lo, self.hi = self.points.min(axis=0), self.points.max(axis=0)
        else:
            self.lo = self.hi = np.zeros(3)
        self.yaw_bins = int(yaw_bins)
        self._columns = tuple(np.ascontiguousarray(self.points[:, k]) for k in range(3))
        self._trees: dict[tuple[int, float], cKDTree] = {}

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def column(self, axis: int) -> npt.NDArray[np.float64]:
        """(M,) one coordinate of every point, contiguous."""
        return self._columns[axis]

    def bin_angle(self, yaw_bin: int) -> float:
        """The yaw of a bin, rad (bins split a quarter turn: boxes repeat every 90°)."""
        return 0.5 * np.pi * yaw_bin / self.yaw_bins

    def tree(self, yaw_bin: int, z_scale: float = 1.0) -> cKDTree:
        """The KD-tree of the points turned by ``-bin_angle(yaw_bin)`` about world z, z times ``z_scale``."""
        key = (yaw_bin, z_scale)
        if key not in self._trees:
            turned = self.points @ yaw_rotation(self.bin_angle(yaw_bin))  # p @ Rz = Rz(-a) p
            turned[:, 2] *= z_scale
            self._trees[key] = cKDTree(turned, balanced_tree=False, compact_nodes=False)
        return self._trees[key]


def yaw_rotation(angle: float) -> npt.NDArray[np.float64]:
    """(3, 3) rotation by ``angle`` rad about world z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Gathered:
    """(candidate, point) pairs from :func:`gather`, with each pair's grasp-frame point.

    Attributes:
        cand: (K,) candidate index.
        point: (K,) point index into the cloud.
        xyz: (3, K) the point in the candidate's grasp frame (rows x, y, z), m.
        owned: (K,) True for exactly one pair per (candidate, point) among the points
            inside the boxes searched (pairs of points outside every box are False);
            counting owned pairs counts distinct points.
    """

    cand: npt.NDArray[np.intp]
    point: npt.NDArray[np.intp]
    xyz: npt.NDArray[np.float64]
    owned: npt.NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.cand.shape[0])


def _yaw_bins(R: npt.NDArray[np.float64], bins: int) -> npt.NDArray[np.int64]:
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0]) % (0.5 * np.pi)
    return np.rint(yaw / (0.5 * np.pi / bins)).astype(np.int64) % bins


def _probes(
    index: CloudIndex, R: npt.NDArray[np.float64], origin: npt.NDArray[np.float64],
    lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64], counts: npt.NDArray[np.int64],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cells of one box per candidate: (P,) candidate, (P,) cell id, (P, 3) centres, (P,) cube half sides."""
    size = np.maximum(hi - lo, 0.0)
    axes = [(np.arange(k) + 0.5) / k for k in counts]
    fractions = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)  # (C, 3)
    centres = lo[:, None, :] + fractions[None] * size[:, None, :]  # (N, C, 3) grasp frame
    world = origin[:, None, :] + np.einsum("nij,ncj->nci", R, centres)  # (N, C, 3)
    half = 0.5 * size / counts  # (N, 3)
    # Cells whose bounding cube misses the cloud's bounding box, and empty boxes, are dropped.
    reach = np.einsum("nij,nj->ni", np.abs(R), half)  # world half extents
    outside = np.maximum(np.maximum(index.lo - world, world - index.hi), 0.0)
    keep = (outside <= reach[:, None, :] + TOLERANCE).all(axis=2) & (hi >= lo).all(axis=1)[:, None]
    cand, cell_id = np.nonzero(keep)
    return cand, cell_id, world[cand, cell_id], half[cand]


def gather(
    index: CloudIndex,
    T_world_grasp: npt.NDArray[np.float64],
    lo: npt.NDArray[np.float64],
    hi: npt.NDArray[np.float64],
    cell: float,
) -> Gathered:
    """Every (candidate, point) pair with the point possibly inside one of a candidate's boxes.

    Each box is cut into a grid of cells of at most ``cell`` a side in the grasp
    frame. Candidates are grouped by yaw (``index.yaw_bins`` bins); in each group's
    turned cloud a cell's bounding box is covered by a cube (a Chebyshev ball), and
    cubes of about one size are answered together by one
    ``cKDTree.sparse_distance_matrix`` call. A pair is *owned* when its point lies in
    the cell that found it and in no earlier box of the candidate, so each point
    inside the boxes is owned exactly once.

    Args:
        index: the cloud and its trees.
        T_world_grasp: (N, 4, 4) grasp poses.
        lo, hi: (N, B, 3) boxes in each grasp frame, m; a box with hi < lo on any
            axis is empty.
        cell: largest cell side, m.
    """
    n, n_boxes = lo.shape[:2]
    empty = Gathered(np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros((3, 0)), np.zeros(0, bool))
    if n == 0 or len(index) == 0:
        return empty
    R = T_world_grasp[:, :3, :3]
    origin = T_world_grasp[:, :3, 3]
    yaw_bin = _yaw_bins(R, index.yaw_bins)
    turns = np.stack([yaw_rotation(index.bin_angle(b)) for b in range(index.yaw_bins)])  # (Y, 3, 3)
    R_turned = np.einsum("nji,njk->nik", turns[yaw_bin], R)  # Rz(-a) R
    size = np.maximum(hi - lo, 0.0)
    grids = [np.maximum(np.ceil(size[:, b].max(axis=0) / cell - 1e-9).astype(np.int64), 1) for b in range(n_boxes)]
    cand_parts, point_parts, box_parts, cell_parts = [], [], [], []
    for b in range(n_boxes):
        cand, cell_id, world, half = _probes(index, R, origin, lo[:, b], hi[:, b], grids[b])
        if cand.size == 0:
            continue
        turned = np.einsum("pji,pj->pi", turns[yaw_bin[cand]], world)  # Rz(-a) p
        reach = np.einsum("pij,pj->pi", np.abs(R_turned[cand]), half)  # (P, 3) half extents, turned frame
        # Stretch z so the typical cell is a cube: its cube then hugs it on every axis.
        z_scale = float(np.round(np.median(reach[:, :2].max(axis=1)) / max(np.median(reach[:, 2]), TOLERANCE), 1))
        z_scale = max(z_scale, 0.1)
        turned[:, 2] *= z_scale
        radius = np.maximum(reach[:, :2].max(axis=1), z_scale * reach[:, 2]) * (1 + 1e-9) + TOLERANCE
        size_bin = np.floor(np.log(radius / radius.min()) / np.log(RADIUS_BIN)).astype(np.int64)
        groups = yaw_bin[cand] * (size_bin.max() + 1) + size_bin
        for group in np.unique(groups):
            chosen = np.flatnonzero(groups == group)
            probes = cKDTree(turned[chosen])
            pairs = probes.sparse_distance_matrix(
                index.tree(int(yaw_bin[cand[chosen[0]]]), z_scale), float(radius[chosen].max()), p=np.inf,
                output_type="ndarray",
            )
            hit = chosen[pairs["i"]]
            cand_parts.append(cand[hit])
            cell_parts.append(cell_id[hit])
            box_parts.append(np.full(hit.shape[0], b, dtype=np.int8))
            point_parts.append(pairs["j"].astype(np.intp))
    if not cand_parts:
        return empty
    cand = np.concatenate(cand_parts).astype(np.intp)
    point = np.concatenate(point_parts)
    box = np.concatenate(box_parts)
    cell_id = np.concatenate(cell_parts)
    xyz = to_grasp_frames(index, T_world_grasp, cand, point)
    return Gathered(cand, point, xyz, _owned(xyz, cand, box, cell_id, lo, hi, grids))


def _owned(
    xyz: np.ndarray, cand: np.ndarray, box: np.ndarray, cell_id: np.ndarray,
    lo: np.ndarray, hi: np.ndarray, grids: list[np.ndarray],
) -> np.ndarray:
    owned = np.zeros(cand.shape[0], dtype=bool)
    earlier = np.zeros(cand.shape[0], dtype=bool)
    for b in range(lo.shape[1]):
        counts = grids[b]
        within = np.ones(cand.shape[0], dtype=bool)
        own_cell = np.zeros(cand.shape[0], dtype=np.int64)
        for axis in range(3):
            low, high = lo[:, b, axis][cand], hi[:, b, axis][cand]
            value = xyz[axis]
            within &= (value >= low) & (value <= high)
            step = np.maximum(high - low, TOLERANCE) / counts[axis]
            index_axis = np.clip(np.floor((value - low) / step), 0, counts[axis] - 1).astype(np.int64)
            own_cell = own_cell * counts[axis] + index_axis
        owned |= (box == b) & within & ~earlier & (own_cell == cell_id)
        earlier |= within
    return owned


def to_grasp_frames(
    index: CloudIndex,
    T_world_grasp: npt.NDArray[np.float64],
    cand: npt.NDArray[np.intp],
    point: npt.NDArray[np.intp],
) -> npt.NDArray[np.float64]:
    """(3, K) cloud point ``point[k]`` in the grasp frame of candidate ``cand[k]`` (rows x, y, z), m."""
    out = np.zeros((3, cand.shape[0]))
    delta = [index.column(a)[point] - T_world_grasp[:, a, 3][cand] for a in range(3)]
    for axis in range(3):
        for a in range(3):
            component = T_world_grasp[:, a, axis]  # world component a of grasp axis
            if np.any(component):  # top-down frames skip the zero components
                out[axis] += delta[a] * component[cand]
    return out


def inside_any(
    xyz: npt.NDArray[np.float64],
    cand: npt.NDArray[np.intp],
    lo: npt.NDArray[np.float64],
    hi: npt.NDArray[np.float64],
) -> npt.NDArray[np.bool_]:
    """(K,) whether point xyz[:, k] is inside any of candidate cand[k]'s boxes (N, B, 3), boundaries included."""
    inside = np.zeros(xyz.shape[1], dtype=bool)
    for b in range(lo.shape[1]):
        within = np.ones(xyz.shape[1], dtype=bool)
        for axis in range(3):
            within &= (xyz[axis] >= lo[:, b, axis][cand]) & (xyz[axis] <= hi[:, b, axis][cand])
        inside |= within
    return inside


def inside_hand(
    xyz: npt.NDArray[np.float64],
    half_opening: npt.NDArray[np.float64],
    hand: GripperSpec,
    pregrasp_distance: float,
    enlarge: float = 0.0,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Which points are inside the swept fingers and the swept palm (:func:`hand_boxes`).

    Args:
        xyz: (3, K) points in their candidates' grasp frames, m.
        half_opening: (K,) half the opening of each point's candidate, m.
        hand: the hand.
        pregrasp_distance: sweep length, m.
        enlarge: box growth on every side, m.

    Returns:
        (K,) inside a finger box, (K,) inside the palm box.
    """
    x, y, z = xyz
    palm_bottom = hand.tip_offset - hand.finger_depth
    ay = np.abs(y)
    fingers = (
        (np.abs(x) <= 0.5 * hand.finger_width + enlarge)
        & (z >= palm_bottom - pregrasp_distance - enlarge) & (z <= hand.tip_offset + enlarge)
        & (ay >= half_opening - enlarge) & (ay <= half_opening + hand.finger_thickness + enlarge)
    )
    px, py, pz = hand.palm_size
    palm = (
        (np.abs(x) <= 0.5 * px + enlarge) & (ay <= 0.5 * py + enlarge)
        & (z >= palm_bottom - pz - pregrasp_distance - enlarge) & (z <= palm_bottom + enlarge)
    )
    return fingers, palm


# --------------------------------------------------------------------------- the check


def swept_point_counts(
    index: CloudIndex,
    T_world_grasp: npt.NDArray[np.float64],
    opening: npt.ArrayLike,
    hand: GripperSpec,
    pregrasp_distance: float = PREGRASP_DISTANCE,
    enlarge: float = 0.0,
) -> npt.NDArray[np.int64]:
    """(N,) number of cloud points inside each candidate's swept hand volume.

    Args:
        index: the scene cloud (all of it, the table included) and its trees.
        T_world_grasp: (N, 4, 4) grasp poses (the TCP frame).
        opening: (N,) finger openings, m.
        hand: the hand's boxes.
        pregrasp_distance: the straight approach's length, m.
        enlarge: grow every box by this on every side, m.
    """
    T_world_grasp = np.asarray(T_world_grasp, dtype=np.float64).reshape(-1, 4, 4)
    opening = np.asarray(opening, dtype=np.float64).reshape(-1)
    n = T_world_grasp.shape[0]
    lo, hi = hand_boxes(hand, opening, pregrasp_distance, enlarge)
    fingers = gather(index, T_world_grasp, lo[:, :2], hi[:, :2], FINGER_CELL)
    palm = gather(index, T_world_grasp, lo[:, 2:], hi[:, 2:], PALM_CELL)
    # A point inside a finger box and the palm box is counted once (with the fingers).
    in_fingers, _ = inside_hand(palm.xyz, 0.5 * opening[palm.cand], hand, pregrasp_distance, enlarge)
    return (np.bincount(fingers.cand[fingers.owned], minlength=n)
            + np.bincount(palm.cand[palm.owned & ~in_fingers], minlength=n)).astype(np.int64)
