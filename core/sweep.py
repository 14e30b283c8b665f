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

Points are gathered per candidate with a KD-tree (scipy ``cKDTree``): only the
cloud inside the world bounds of all boxes is searched; candidates are grouped by
yaw, and the cloud is turned by each group's yaw and stretched per axis so that a
box of the typical aspect is about a cube; each candidate's region (a box in its
grasp frame, cut into cells when large) is then covered by a cube (a Chebyshev
ball), and one ``sparse_distance_matrix`` call per yaw group and cube size returns
every (cell, point) pair at once. The exact tests then run on those pairs in the
grasp frame with numpy, for all candidates together.
"""

from __future__ import annotations

import threading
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
# The enlarged swept volume of the clearance count grows by this on every side; below
# TABLE_MARGIN, so the table under the fingertips is not a near miss.
ENLARGE = 0.003  # m
MARGIN_CAP = 0.010  # m, free margins are reported up to this
CLOUD_STRIDE = 4  # pixel stride of the checked cloud: 4 px is 3.2 mm at 0.6 m
# Gather cells (grasp frame), largest side. The trees' axis scales make a box of the
# typical aspect a cube, so one cell per finger or palm region is the cheapest (measured
# on pile_000: 0.35 s CPU against 0.62 s with 32 / 60 mm cells, whose cubes overlap their
# neighbours). Yaw bins of 15° leave boxes within 7.5° of axis-aligned in their bin's
# turned cloud.
FINGER_CELL = 0.080  # m, above a finger region's sides (about 27 x 50 x 65 mm)
PALM_CELL = 0.250  # m, above the palm region's (about 70 x 215 x 215 mm)
YAW_BINS = 6
RADIUS_BIN = 1.5  # cube sizes within this ratio share one tree query (each cell then keeps its own)
TOLERANCE = 1e-9  # m
# The trees' axis scales are whole powers of this (few distinct trees): 2 against 1.4 is about
# 8 % less CPU on pile_000 and packed_000 (half the trees and queries outweigh looser cubes).
SCALE_RATIO = 2.0
# Leaf sizes of the cloud's trees and of each query's tree of cube centres: large cloud
# leaves and small probe leaves are the cheapest dual traversal (measured on pile_000:
# about 10 % less CPU than 16 and 16). They change the work, never the pairs found.
CLOUD_LEAF = 64
PROBE_LEAF = 8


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

    Safe to share between threads: each tree is built once, by the first that needs it.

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
        self._trees: dict[tuple[int, tuple[float, float, float]], cKDTree] = {}
        self._locks: dict[tuple, threading.Lock] = {}
        self._guard = threading.Lock()

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def column(self, axis: int) -> npt.NDArray[np.float64]:
        """(M,) one coordinate of every point, contiguous."""
        return self._columns[axis]

    def _lock(self, key: tuple) -> threading.Lock:
        with self._guard:
            return self._locks.setdefault(key, threading.Lock())

    def within(
        self, lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
    ) -> tuple[CloudIndex, npt.NDArray[np.intp] | None]:
        """The points inside a world box (boundaries included), as an index of their own.

        Returns:
            the sub-index (``self`` when every point is inside) and (M',) the kept points'
            indices into ``self.points`` (None when every point is inside).
        """
        inside = np.all((self.points >= lo) & (self.points <= hi), axis=1)
        if inside.all():
            return self, None
        return CloudIndex(self.points[inside], self.yaw_bins), np.flatnonzero(inside)

    def bin_angle(self, yaw_bin: int) -> float:
        """The yaw of a bin, rad (bins split a quarter turn: boxes repeat every 90°)."""
        return 0.5 * np.pi * yaw_bin / self.yaw_bins

    def tree(self, yaw_bin: int, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> cKDTree:
        """The KD-tree of the points turned by ``-bin_angle(yaw_bin)`` about world z, then each axis
        times ``scale`` (so that a box of about that aspect is a cube in the tree's space)."""
        key = (yaw_bin, scale)
        tree = self._trees.get(key)
        if tree is not None:
            return tree
        with self._lock(("tree", key)):
            if key not in self._trees:
                turned = self.points @ yaw_rotation(self.bin_angle(yaw_bin))  # p @ Rz = Rz(-a) p
                turned *= np.asarray(scale)
                self._trees[key] = cKDTree(turned, leafsize=CLOUD_LEAF, balanced_tree=False, compact_nodes=False)
        return self._trees[key]


def yaw_rotation(angle: float) -> npt.NDArray[np.float64]:
    """(3, 3) rotation by ``angle`` rad about world z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Gathered:
    """(candidate, point) pairs from :func:`gather`, with each pair's grasp-frame point.

    Each point inside a candidate's boxes appears once for that candidate (counting a
    candidate's pairs counts distinct points), and no other point does.

    Attributes:
        cand: (K,) candidate index.
        point: (K,) point index into the cloud.
        xyz: (3, K) the point in the candidate's grasp frame (rows x, y, z), m.
    """

    cand: npt.NDArray[np.intp]
    point: npt.NDArray[np.intp]
    xyz: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.cand.shape[0])


def _yaw_bins(R: npt.NDArray[np.float64], bins: int) -> npt.NDArray[np.int64]:
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0]) % (0.5 * np.pi)
    return np.rint(yaw / (0.5 * np.pi / bins)).astype(np.int64) % bins


def _rotate(R: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(N, ..., 3) R[n] @ v[n, ...] for (N, 3, 3) R, written out (faster than einsum on 3x3)."""
    shape = (R.shape[0],) + (1,) * (v.ndim - 2)
    return np.stack(
        [sum(R[:, i, j].reshape(shape) * v[..., j] for j in range(3)) for i in range(3)], axis=-1
    )


def _probes(
    index: CloudIndex, R: npt.NDArray[np.float64], origin: npt.NDArray[np.float64],
    lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64], counts: npt.NDArray[np.int64],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cells of one box per candidate: (P,) candidate, (P,) cell id, (P, 3) world centres, (N, 3) cell half sides."""
    size = np.maximum(hi - lo, 0.0)
    axes = [(np.arange(k) + 0.5) / k for k in counts]
    fractions = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)  # (C, 3)
    centres = lo[:, None, :] + fractions[None] * size[:, None, :]  # (N, C, 3) grasp frame
    world = origin[:, None, :] + _rotate(R, centres)  # (N, C, 3)
    half = 0.5 * size / counts  # (N, 3)
    # Cells whose bounding cube misses the cloud's bounding box, and empty boxes, are dropped.
    reach = _rotate(np.abs(R), half)  # world half extents
    outside = np.maximum(np.maximum(index.lo - world, world - index.hi), 0.0)
    keep = (outside <= reach[:, None, :] + TOLERANCE).all(axis=2) & (hi >= lo).all(axis=1)[:, None]
    cand, cell_id = np.nonzero(keep)
    return cand, cell_id, world[cand, cell_id], half


def _cube_scales(reach: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(P, 2) y and z scales (x = 1) that make (P, 3) half extents about equal.

    Scales are whole powers of ``SCALE_RATIO``, so that few distinct trees and queries
    are needed.
    """
    ratio = reach[:, :1] / np.maximum(reach[:, 1:], TOLERANCE)
    return SCALE_RATIO ** np.rint(np.log(ratio) / np.log(SCALE_RATIO))


def gather(
    index: CloudIndex,
    T_world_grasp: npt.NDArray[np.float64],
    lo: npt.NDArray[np.float64],
    hi: npt.NDArray[np.float64],
    cell: float,
    narrow: bool = True,
) -> Gathered:
    """Every (candidate, point) pair with the point inside one of the candidate's boxes, once.

    Each box is cut into a grid of cells of at most ``cell`` a side in the grasp
    frame. Candidates are grouped by yaw (``index.yaw_bins`` bins); in each group's
    turned cloud a cell's bounding box is covered by a cube (a Chebyshev ball), and
    cubes of about one size are answered together by one
    ``cKDTree.sparse_distance_matrix`` call. The exact tests then keep a pair when its
    point lies in its box, in the cell that found it and in no earlier box of the
    candidate, so each point inside the boxes is kept exactly once.

    Args:
        index: the cloud and its trees.
        T_world_grasp: (N, 4, 4) grasp poses.
        lo, hi: (N, B, 3) boxes in each grasp frame, m; a box with hi < lo on any
            axis is empty.
        cell: largest cell side, m.
        narrow: search only the points inside the world bounds of every box (a
            sub-cloud with trees of its own); False searches ``index`` as it is (the
            caller has cut it, e.g. once for several calls that then share its trees).
    """
    n, n_boxes = lo.shape[:2]
    empty = Gathered(np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros((3, 0)))
    if n == 0 or len(index) == 0:
        return empty
    # Only points inside the world bounds of every box can be found: search those alone
    # (above a table the hand never reaches, most of the cloud drops out here).
    index, kept = index.within(*world_bounds(T_world_grasp, lo, hi)) if narrow else (index, None)
    if len(index) == 0:
        return empty
    R = T_world_grasp[:, :3, :3]
    origin = T_world_grasp[:, :3, 3]
    yaw_bin = _yaw_bins(R, index.yaw_bins)
    angles = np.array([index.bin_angle(b) for b in range(index.yaw_bins)])
    turns = np.stack([yaw_rotation(a) for a in angles])  # (Y, 3, 3)
    R_turned = np.matmul(turns[yaw_bin].transpose(0, 2, 1), R)  # Rz(-a) R
    size = np.maximum(hi - lo, 0.0)
    grids = [np.maximum(np.ceil(size[:, b].max(axis=0) / cell - 1e-9).astype(np.int64), 1) for b in range(n_boxes)]
    multi_cell = any((grid > 1).any() for grid in grids)  # else every cell id is 0
    cand_parts, point_parts, box_parts, cell_parts = [], [], [], []
    for b in range(n_boxes):
        cand, cell_id, world, half = _probes(index, R, origin, lo[:, b], hi[:, b], grids[b])
        if cand.size == 0:
            continue
        c, s = np.cos(angles)[yaw_bin[cand]], np.sin(angles)[yaw_bin[cand]]
        turned = np.stack(  # Rz(-a) p
            [c * world[:, 0] + s * world[:, 1], c * world[:, 1] - s * world[:, 0], world[:, 2]], axis=1
        )
        reach = _rotate(np.abs(R_turned), half)[cand]  # (P, 3) half extents, turned frame
        # Stretch y and z so that each cell is about a cube: its cube then hugs it on every
        # axis. Cells of one yaw bin, stretch and cube size are answered together.
        stretch = _cube_scales(reach)  # (P, 2) y and z scales
        scaled = reach.copy()
        scaled[:, 1:] *= stretch
        radius = scaled.max(axis=1) * (1 + 1e-9) + TOLERANCE
        size_bin = np.floor(np.log(radius / radius.min()) / np.log(RADIUS_BIN)).astype(np.int64)
        levels = np.rint(np.log(stretch) / np.log(SCALE_RATIO)).astype(np.int64)
        levels -= levels.min(axis=0)
        key = yaw_bin[cand]  # one integer per (yaw bin, y stretch, z stretch, cube size)
        for part in (levels[:, 0], levels[:, 1], size_bin):
            key = key * (int(part.max()) + 1) + part
        order = np.argsort(key)
        bounds = np.flatnonzero(np.diff(key[order])) + 1
        for chosen in np.split(order, bounds):
            scale = (1.0, float(stretch[chosen[0], 0]), float(stretch[chosen[0], 1]))
            probes = cKDTree(turned[chosen] * np.asarray(scale), leafsize=PROBE_LEAF)
            pairs = probes.sparse_distance_matrix(
                index.tree(int(yaw_bin[cand[chosen[0]]]), scale), float(radius[chosen].max()), p=np.inf,
                output_type="ndarray",
            )
            # The query's cube is the group's largest; each cell's own cube (its radius) already
            # holds every point of the cell, so the pairs beyond it are dropped before the exact
            # tests (a cheap cut of the group's over-fetch; the pairs kept at the end are the same).
            probe = pairs["i"]
            mine = np.flatnonzero(pairs["v"] <= radius[chosen].take(probe))
            probe = probe.take(mine)
            cand_parts.append(cand.take(chosen).take(probe))
            if multi_cell:
                cell_parts.append(cell_id.take(chosen).take(probe))
            if n_boxes > 1:
                box_parts.append(np.full(probe.shape[0], b, dtype=np.intp))
            point_parts.append(pairs["j"].take(mine))
    if not cand_parts:
        return empty
    cand = np.concatenate(cand_parts).astype(np.intp, copy=False)
    point = np.concatenate(point_parts)
    box = np.concatenate(box_parts) if n_boxes > 1 else np.zeros(cand.shape[0], dtype=np.intp)
    cell_id = np.concatenate(cell_parts) if multi_cell else None
    xyz = to_grasp_frames(index, T_world_grasp, cand, point)
    owned = _owned(xyz, cand, box, cell_id, lo, hi, grids)
    point = point.take(owned)
    return Gathered(cand.take(owned), point if kept is None else kept.take(point), xyz.take(owned, axis=1))


def world_bounds(
    T_world_grasp: npt.NDArray[np.float64], lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(3,) lower and (3,) upper corner of the world box bounding every non-empty box (N, B, 3)."""
    R = T_world_grasp[:, :3, :3]
    centre = 0.5 * (lo + hi)  # (N, B, 3) grasp frame
    half = 0.5 * np.maximum(hi - lo, 0.0)
    world = T_world_grasp[:, None, :3, 3] + _rotate(R, centre)  # the bounds need not be exact to the ulp:
    reach = _rotate(np.abs(R), half)  # TOLERANCE covers the rounding, the exact tests come later
    real = (hi >= lo).all(axis=2)
    if not real.any():
        return np.full(3, np.inf), np.full(3, -np.inf)
    lower, upper = world - reach, world + reach
    if not real.all():
        lower, upper = lower[real], upper[real]
    return lower.reshape(-1, 3).min(axis=0) - TOLERANCE, upper.reshape(-1, 3).max(axis=0) + TOLERANCE


def _overlapping(lo: np.ndarray, hi: np.ndarray, earlier: int, later: int) -> np.ndarray:
    """(N,) whether box ``earlier`` and box ``later`` of each candidate share a point (boundaries included)."""
    return ((lo[:, earlier] <= hi[:, later]) & (lo[:, later] <= hi[:, earlier])).all(axis=1)


def _owned(
    xyz: np.ndarray, cand: np.ndarray, box: np.ndarray, cell_id: np.ndarray | None,
    lo: np.ndarray, hi: np.ndarray, grids: list[np.ndarray],
) -> np.ndarray:
    """(K',) ascending indices of the pairs whose point is inside their box, in the cell that
    found it, and in no earlier box of the candidate (each such point once per candidate).
    ``cell_id`` None: every box is one cell."""
    n_boxes = lo.shape[1]
    flat = cand * n_boxes + box if n_boxes > 1 else cand  # the pair's own box among the (N * B) boxes
    lo_axes = [np.ascontiguousarray(lo[..., axis]).reshape(-1) for axis in range(3)]  # (N * B,) each
    hi_axes = [np.ascontiguousarray(hi[..., axis]).reshape(-1) for axis in range(3)]
    counts = np.stack(grids)  # (B, 3)

    def bound(values: np.ndarray) -> np.ndarray | np.float64:
        """Each pair's bound; one value when every box has it (a finger's sides)."""
        return values[0] if (values == values[0]).all() else values.take(flat)

    within = xyz[0] >= bound(lo_axes[0])
    within &= xyz[0] <= bound(hi_axes[0])
    for axis in (1, 2):
        within &= xyz[axis] >= bound(lo_axes[axis])
        within &= xyz[axis] <= bound(hi_axes[axis])
    rows = np.flatnonzero(within)
    if cell_id is not None:
        flat_rows, box_rows = flat.take(rows), box.take(rows)
        own_cell = np.zeros(rows.shape[0], dtype=np.int64)
        for axis in range(3):
            if (counts[:, axis] == 1).all():
                continue  # one cell along this axis: index 0
            low, high = lo_axes[axis].take(flat_rows), hi_axes[axis].take(flat_rows)
            count = counts[box_rows, axis]
            step = np.maximum(high - low, TOLERANCE) / count
            index_axis = np.minimum(((xyz[axis].take(rows) - low) / step).astype(np.int64), count - 1)
            own_cell = own_cell * count + index_axis
        rows = rows.take(np.flatnonzero(own_cell == cell_id.take(rows)))
    # A point also inside an earlier box belongs to that one; only candidates whose boxes
    # overlap can have such points.
    for later_box in range(1, n_boxes):
        for earlier in range(later_box):
            overlap = _overlapping(lo, hi, earlier, later_box)
            if not overlap.any():
                continue
            cand_rows = cand.take(rows)
            suspects = np.flatnonzero((box.take(rows) == later_box) & overlap.take(cand_rows))
            if suspects.size == 0:
                continue
            pairs, owner = rows.take(suspects), cand_rows.take(suspects)
            inside = np.ones(pairs.shape[0], dtype=bool)
            for axis in range(3):
                value = xyz[axis].take(pairs)
                inside &= (value >= lo[owner, earlier, axis]) & (value <= hi[owner, earlier, axis])
            rows = np.delete(rows, suspects[inside])
    return rows


def to_grasp_frames(
    index: CloudIndex,
    T_world_grasp: npt.NDArray[np.float64],
    cand: npt.NDArray[np.intp],
    point: npt.NDArray[np.intp],
) -> npt.NDArray[np.float64]:
    """(3, K) cloud point ``point[k]`` in the grasp frame of candidate ``cand[k]`` (rows x, y, z), m.

    Row ``axis`` is the sum over world axes a (in order, those where some frame's
    component is non-zero) of ``(point_a - origin_a) * R[a, axis]``.
    """
    out = np.empty((3, cand.shape[0]))
    delta = [index.column(a).take(point) - np.ascontiguousarray(T_world_grasp[:, a, 3]).take(cand) for a in range(3)]
    term = np.empty(cand.shape[0])
    for axis in range(3):
        started = False
        for a in range(3):
            component = np.ascontiguousarray(T_world_grasp[:, a, axis])  # world component a of grasp axis
            if not np.any(component):
                continue  # top-down frames skip the zero components
            # The first term is written, the others added (0 + t is t: the same sum).
            target = term if started else out[axis]
            if (component == component[0]).all():  # one value for every frame (-1 for z of top-down ones)
                np.multiply(delta[a], component[0], out=target)
            else:
                np.multiply(delta[a], component.take(cand), out=target)
            if started:
                out[axis] += term
            started = True
        if not started:
            out[axis] = 0.0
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
    xyz: npt.NDArray[np.float64] | tuple[npt.NDArray[np.float64], ...],
    half_opening: npt.NDArray[np.float64],
    hand: GripperSpec,
    pregrasp_distance: float,
    enlarge: float = 0.0,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Which points are inside the swept fingers and the swept palm (:func:`hand_boxes`).

    Args:
        xyz: (3, K) points in their candidates' grasp frames (or the three (K,) rows), m.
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
    return (np.bincount(fingers.cand, minlength=n)
            + np.bincount(palm.cand.take(np.flatnonzero(~in_fingers)), minlength=n)).astype(np.int64)
