"""Fit the executing hand to each candidate: its opening and depth from the free space, and the approach check.

For each candidate (a top-down pose at the contacts' midpoint):

1. **Depth.** The grasp origin (the TCP) goes ``depth`` further along the approach.
   Allowed depths keep both contacts on the finger pads (``pad_margin`` inside their
   ends) and the fingertips ``table_margin`` above the table; ``depth_levels``
   depths from the deepest allowed to the shallowest are tried, deepest first. When
   the contacts' heights differ by more than a pad, the fingers go as deep as keeps
   the higher contact on the pad (the fingers close on the faces below it).
2. **Opening.** At each depth, per finger: the nearest cloud point outside the
   contact, in the finger's path (its x extent, from the palm's underside to the
   fingertip); the opening is the widest the hand allows that keeps
   ``finger_clearance`` from that point, and at least the contacts' width across the
   closing direction plus ``opening_margin`` a side.
3. **Check.** The first depth where the fingers fit and the swept palm holds no
   point wins; when none does, the deepest depth at the narrowest opening is kept
   and the candidate is an approach collision. The count of cloud points inside the
   swept volume (:mod:`core.sweep`) and the clearance figures are reported.

Everything is vectorised over candidates: one KD-tree gather of every candidate's
region of interest, then numpy reductions per depth. The candidates can be split
across threads (``workers``; the KD-tree queries and the large numpy operations
release the GIL): the parts search one cut cloud and share its trees, and are joined
in candidate order, so the result is the same bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import partial

import numpy as np
import numpy.typing as npt

from core.sweep import (
    FINGER_CELL,
    PALM_CELL,
    CloudIndex,
    SweepConfig,
    gather,
    inside_any,
    inside_hand,
    palm_covers_fingers,
    world_bounds,
)
from core.threads import run_parts

TINY = 1e-9  # m, below any length that matters
# Parts of a threaded fit per thread (the threads share them out as they go). One: at low load
# it is the fastest (pile_000, best of 10 in turns: 5-10 % below two); two had 5-15 % lower
# median times with another job loading the machine to 7.
PARTS_PER_WORKER = 1


@dataclass(frozen=True)
class HandFit:
    """The fitted hand per candidate (struct of arrays, N candidates).

    Attributes:
        T_world_grasp: (N, 4, 4) grasp poses after the depth shift.
        opening: (N,) finger opening, m.
        depth: (N,) shift of the grasp origin along the approach past the contacts'
            midpoint, m (positive = deeper).
        swept_points: (N,) cloud points inside the swept volume (0 = free approach).
        enlarged_points: (N,) cloud points inside the volume grown by ``enlarge``.
        finger_margin: (N, 2) free gap outside the finger at contact 1 (-y) and at
            contact 2 (+y), m, capped at ``margin_cap``; negative inside a point.
        palm_margin: (N,) gap between the palm's underside and the highest point
            below it, m, capped at ``margin_cap``; negative when a point is above it.
    """

    T_world_grasp: npt.NDArray[np.float64]
    opening: npt.NDArray[np.float64]
    depth: npt.NDArray[np.float64]
    swept_points: npt.NDArray[np.int64]
    enlarged_points: npt.NDArray[np.int64]
    finger_margin: npt.NDArray[np.float64]
    palm_margin: npt.NDArray[np.float64]

    @property
    def collides(self) -> npt.NDArray[np.bool_]:
        """(N,) True where the approach meets cloud points."""
        return self.swept_points > 0

    @classmethod
    def concat(cls, parts: Sequence[HandFit]) -> HandFit:
        """The fits of several groups of candidates, one after the other."""
        if len(parts) == 1:
            return parts[0]
        return cls(**{f.name: np.concatenate([getattr(part, f.name) for part in parts]) for f in fields(cls)})


def depth_range(
    T_base: npt.NDArray[np.float64],
    contacts_local: npt.NDArray[np.float64],
    table_z: float,
    config: SweepConfig,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(N,) shallowest and (N,) deepest allowed depth, m (equal when the rules conflict).

    Args:
        T_base: (N, 4, 4) poses at the contacts' midpoint.
        contacts_local: (N, k, 3) contacts in those frames, m.
        table_z: the table plane's height, m.
        config: the hand and margins.
    """
    hand = config.hand
    z = contacts_local[..., 2]
    # Pad: tip - pad_length + margin <= z - depth <= tip - margin for every contact.
    shallow = z.max(axis=1) - (hand.tip_offset - config.pad_margin)
    deep = z.min(axis=1) - (hand.tip_offset - hand.pad_length + config.pad_margin)
    # Table: the fingertip face's lowest corner (at the widest opening) stays above it.
    R = T_base[:, :3, :3]
    reach_y = 0.5 * hand.max_width + hand.finger_thickness
    lowest = (
        T_base[:, 2, 3] + hand.tip_offset * R[:, 2, 2]
        - 0.5 * hand.finger_width * np.abs(R[:, 2, 0]) - reach_y * np.abs(R[:, 2, 1])
    )
    down = -R[:, 2, 2]
    room = lowest - (table_z + config.table_margin)
    table_limit = np.where(down > TINY, room / np.maximum(down, TINY), np.inf)
    deep = np.minimum(deep, table_limit)
    shallow = np.minimum(shallow, deep)
    return shallow, deep


def _regions(
    half_min: npt.NDArray[np.float64], shallow: npt.NDArray[np.float64], deep: npt.NDArray[np.float64],
    config: SweepConfig,
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Regions of interest in the base frames: (finger lo, hi) (N, 2, 3) and (palm lo, hi) (N, 1, 3)."""
    hand = config.hand
    n = half_min.shape[0]
    grow = config.enlarge
    outward = max(config.enlarge, config.margin_cap + config.finger_clearance)
    palm_bottom = hand.tip_offset - hand.finger_depth
    finger_top = palm_bottom if palm_covers_fingers(hand, hand.max_width) else palm_bottom - config.pregrasp_distance
    fx = 0.5 * hand.finger_width + grow
    y_in = half_min - grow
    y_out = np.full(n, 0.5 * hand.max_width + hand.finger_thickness + outward)
    z_lo = shallow + finger_top - grow
    z_hi = deep + hand.tip_offset + grow
    finger_lo = np.empty((n, 2, 3))
    finger_hi = np.empty((n, 2, 3))
    finger_lo[:, 0] = np.stack([np.full(n, -fx), y_in, z_lo], axis=1)
    finger_hi[:, 0] = np.stack([np.full(n, fx), y_out, z_hi], axis=1)
    finger_lo[:, 1] = np.stack([np.full(n, -fx), -y_out, z_lo], axis=1)
    finger_hi[:, 1] = np.stack([np.full(n, fx), -y_in, z_hi], axis=1)
    px, py, pz = hand.palm_size
    palm_lo = np.empty((n, 1, 3))
    palm_hi = np.empty((n, 1, 3))
    palm_lo[:, 0] = np.stack(
        [np.full(n, -0.5 * px - grow), np.full(n, -0.5 * py - grow),
         shallow + palm_bottom - pz - config.pregrasp_distance - grow], axis=1
    )
    palm_hi[:, 0] = np.stack(
        [np.full(n, 0.5 * px + grow), np.full(n, 0.5 * py + grow),
         deep + palm_bottom + max(grow, config.margin_cap)], axis=1
    )
    return (finger_lo, finger_hi), (palm_lo, palm_hi)


def _segment_min(values: np.ndarray, cand: np.ndarray, mask: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.inf)
    np.minimum.at(out, cand.compress(mask), values.compress(mask))
    return out


def fit_hand(
    index: CloudIndex,
    T_base: npt.NDArray[np.float64],
    contacts_world: npt.NDArray[np.float64],
    table_z: float,
    config: SweepConfig | None = None,
    workers: int = 1,
) -> HandFit:
    """Choose each candidate's depth and opening and check its approach (module docstring).

    Args:
        index: the scene cloud (all of it, the table included) and its trees.
        T_base: (N, 4, 4) grasp poses with the origin at the contacts' midpoint.
        contacts_world: (N, k, 3) the contacts, m.
        table_z: the table plane's height, m.
        config: the hand and the rules.
        workers: threads the candidates are split across (in ``PARTS_PER_WORKER`` parts
            a thread, every k-th candidate to one part; the parts share the cut cloud and
            its trees, and their results go back to candidate order); every candidate's
            fit depends on it alone, so the result is the same for any number.
    """
    config = config or SweepConfig()
    if workers < 1:
        raise ValueError(f"fit_hand: workers must be >= 1, got {workers}")
    hand = config.hand
    T_base = np.asarray(T_base, dtype=np.float64).reshape(-1, 4, 4)
    n = T_base.shape[0]
    R, origin = T_base[:, :3, :3], T_base[:, :3, 3]
    contacts_local = np.einsum("nji,nkj->nki", R, np.asarray(contacts_world, dtype=np.float64) - origin[:, None])
    half_max = 0.5 * hand.max_width
    half_min = np.minimum(np.abs(contacts_local[..., 1]).max(axis=1) + config.opening_margin, half_max)
    shallow, deep = depth_range(T_base, contacts_local, table_z, config)
    levels = config.depth_levels
    steps = np.linspace(0.0, 1.0, levels) if levels > 1 else np.zeros(1)
    depths = deep[None, :] - steps[:, None] * (deep - shallow)[None, :]  # (L, N), deepest first
    fingers, palm = _regions(half_min, shallow, deep, config)
    # The cloud is cut to the regions' bounds once, so that every part searches the same
    # sub-clouds and trees (each built once, by the first part that needs it).
    finger_cloud = index.within(*world_bounds(T_base, *fingers))[0] if n else index
    palm_cloud = index.within(*world_bounds(T_base, *palm))[0] if n else index
    # Every k-th candidate to each of k parts (neighbours in pair order share a contact and so a
    # region of the scene, so the parts get about equal work), PARTS_PER_WORKER parts a thread:
    # a thread done early takes a part left over.
    k = min(workers * PARTS_PER_WORKER if workers > 1 else 1, max(n, 1))
    picks = [np.arange(first, n, k) for first in range(k)]
    parts = [
        partial(
            _fit_part, finger_cloud, palm_cloud, T_base[rows], half_min[rows], depths[:, rows],
            (fingers[0][rows], fingers[1][rows]), (palm[0][rows], palm[1][rows]), config,
        )
        for rows in picks
    ]
    fit = HandFit.concat(run_parts(parts, threads=workers))
    if len(picks) == 1:
        return fit
    order = np.argsort(np.concatenate(picks), kind="stable")  # back to candidate order
    return HandFit(**{f.name: getattr(fit, f.name)[order] for f in fields(HandFit)})


def _fit_part(
    finger_cloud: CloudIndex,
    palm_cloud: CloudIndex,
    T_base: npt.NDArray[np.float64],
    half_min: npt.NDArray[np.float64],
    depths: npt.NDArray[np.float64],
    finger_box: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    palm_box: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    config: SweepConfig,
) -> HandFit:
    """The fit of some candidates (:func:`fit_hand`), from their geometry.

    Args:
        finger_cloud, palm_cloud: the cloud cut to (at least) the bounds of the finger and
            the palm regions.
        T_base: (n, 4, 4) poses at the contacts' midpoint.
        half_min: (n,) the narrowest half opening, m.
        depths: (L, n) the depths tried, deepest first, m.
        finger_box: (n, 2, 3) lo and hi of the finger regions (base frames), m.
        palm_box: (n, 1, 3) lo and hi of the palm region, m.
        config: the hand and the rules.
    """
    hand = config.hand
    n = T_base.shape[0]
    R = T_base[:, :3, :3]
    half_max = 0.5 * hand.max_width
    levels = depths.shape[0]
    (finger_lo, finger_hi), (palm_lo, palm_hi) = finger_box, palm_box
    fingers = gather(finger_cloud, T_base, finger_lo, finger_hi, FINGER_CELL, narrow=False)
    palm = gather(palm_cloud, T_base, palm_lo, palm_hi, PALM_CELL, narrow=False)
    # A point in a finger region and the palm region is kept once (with the finger region):
    # every point of the regions once per candidate.
    palm_own = np.flatnonzero(~inside_any(palm.xyz, palm.cand, finger_lo, finger_hi))
    cand = np.concatenate([fingers.cand, palm.cand.take(palm_own)])
    x, y, z_base = np.concatenate([fingers.xyz, palm.xyz.take(palm_own, axis=1)], axis=1)

    palm_bottom = hand.tip_offset - hand.finger_depth
    finger_top = palm_bottom if palm_covers_fingers(hand, hand.max_width) else palm_bottom - config.pregrasp_distance
    px, py, pz = hand.palm_size
    palm_top = palm_bottom - pz - config.pregrasp_distance
    ax, ay = np.abs(x), np.abs(y)
    in_palm_xy = (ax <= 0.5 * px) & (ay <= 0.5 * py)
    # Points in a finger's path (across its width, beyond the narrowest opening), one slot
    # per candidate and side (2 n + 1 for +y, 2 n for -y), and the points under the palm.
    path = np.flatnonzero((ax <= 0.5 * hand.finger_width) & (ay >= half_min.take(cand)) & (y != 0))
    path_cand = cand.take(path)
    path_slot = 2 * path_cand + (y.take(path) > 0)
    path_ay, path_z = ay.take(path), z_base.take(path)
    palm_rows = np.flatnonzero(in_palm_xy)
    palm_cand, palm_z = cand.take(palm_rows), z_base.take(palm_rows)
    half_open = np.empty((levels, n))
    nearest = np.empty((levels, 2, n))
    fits = np.empty((levels, n), dtype=bool)
    for k in range(levels):
        z = path_z - depths[k].take(path_cand)
        hit = np.flatnonzero((z >= finger_top) & (z <= hand.tip_offset))
        slots = np.full(2 * n, np.inf)
        np.minimum.at(slots, path_slot.take(hit), path_ay.take(hit))
        nearest[k] = slots.reshape(n, 2).T  # row 0: the -y finger (contact 1), row 1: +y
        free = nearest[k].min(axis=0) - hand.finger_thickness - config.finger_clearance
        half_open[k] = np.minimum(half_max, free)
        z = palm_z - depths[k].take(palm_cand)
        palm_blocked = np.bincount(palm_cand.compress((z >= palm_top) & (z <= palm_bottom)), minlength=n) > 0
        fits[k] = (half_open[k] >= half_min - TINY) & ~palm_blocked

    chosen = np.where(fits.any(axis=0), np.argmax(fits, axis=0), 0)
    rows = np.arange(n)
    half = np.where(fits[chosen, rows], half_open[chosen, rows], half_min)
    depth = depths[chosen, rows]
    opening = 2.0 * half

    T = T_base.copy()
    T[:, :3, 3] += depth[:, None] * R[:, :, 2]
    z_tcp = z_base - depth.take(cand)
    half_c = half.take(cand)
    # The volume at rest lies inside the enlarged one (each bound only moves outward), so
    # the points inside it are looked for among the enlarged volume's alone.
    in_fingers, in_palm = inside_hand((x, y, z_tcp), half_c, hand, config.pregrasp_distance, config.enlarge)
    near = np.flatnonzero(in_fingers | in_palm)
    cand_near = cand.take(near)
    enlarged = np.bincount(cand_near, minlength=n).astype(np.int64)
    in_fingers, in_palm = inside_hand(
        (x.take(near), y.take(near), z_tcp.take(near)), half_c.take(near), hand, config.pregrasp_distance
    )
    swept = np.bincount(cand_near.compress(in_fingers | in_palm), minlength=n).astype(np.int64)

    cap = config.margin_cap
    margin = np.minimum(nearest[chosen, :, rows] - (half[:, None] + hand.finger_thickness), cap)
    z_palm = z_tcp.take(palm_rows)
    gap = z_palm - palm_bottom
    under_palm = z_palm >= palm_top
    palm_margin = np.minimum(_segment_min(gap, palm_cand, under_palm, n), cap)
    return HandFit(
        T_world_grasp=T,
        opening=opening,
        depth=depth,
        swept_points=swept,
        enlarged_points=enlarged,
        finger_margin=margin,
        palm_margin=palm_margin,
    )
