"""Benchmark of the hand's swept-volume check and the hand fit (issue 11 §1), side by side in one run.

On a shipped pile (``pile_000`` by default), for a seeded sample of 10,000 pairs:

1. the swept-volume check (``core.sweep.swept_point_counts``: cloud points inside
   the two fingers and the palm swept from the pre-grasp to the grasp) for all
   10,000 fitted grasps at once (target <= 0.2 s), against two per-candidate Python
   loops measured in the same run on a subset and scaled: (a) every cloud point
   transformed into each grasp frame and tested against the boxes, (b) a cKDTree
   ball around each candidate, then the box test; both must give the same counts;
2. the hand fit (``core.hand_fit.fit_hand``: depth, opening and the check);
3. a whole 10,000-pair plan after the per-scene preparation: the 42 features, the
   hand fit, the clearance features, the prefilter and the heuristic ranking with
   the rank order (``grasps_for_pairs`` + ``GraspSet.order``; target <= 0.35 s), against
   the same plan with the features and the fit one after the other (no thread), the
   42 features alone, and ``plan`` end to end.

Wall times are the best of a few runs; CPU times (all threads, the least of the same
runs) are printed beside them because the machine is shared. Prints os.cpu_count() and the load.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [SCENE]``.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

from core.candidates import detect_edge_points, sample_indices, top_down_poses
from core.features import contact_table, pair_features, prepare_context
from core.hand_fit import fit_hand
from core.planners import edge_pairs
from core.planners.edge_pairs import (
    PlannerConfig,
    filtered_depth,
    grasps_for_pairs,
    plan,
    scene_cloud,
    surviving_pairs,
)
from core.scene_io import load_any
from core.sweep import CloudIndex, hand_boxes, swept_point_counts

DEFAULT_SCENE = "pile_000"
SAMPLE = 10_000  # seed 001 §3.3.2
LOOP_SUBSET = 400  # candidates the Python loops run on (then scaled to SAMPLE)
TARGET_CHECK_SECONDS = 0.2
TARGET_PLAN_SECONDS = 0.35
REPEATS = 5  # best of


def best_of(function, repeats: int = REPEATS) -> tuple[float, float, object]:
    """Best wall time, the least CPU time of the runs (on a loaded machine the two are
    often different runs), and the last result."""
    best, best_cpu, result = np.inf, np.inf, None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        result = function()
        best = min(best, time.perf_counter() - start)
        best_cpu = min(best_cpu, time.process_time() - cpu)
    return best, best_cpu, result


def loop_all_points(points: np.ndarray, T: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per candidate: every point into the grasp frame, tested against its three boxes."""
    counts = np.zeros(T.shape[0], dtype=np.int64)
    for n in range(T.shape[0]):
        local = (points - T[n, :3, 3]) @ T[n, :3, :3]
        inside = np.zeros(len(points), dtype=bool)
        for b in range(3):
            inside |= np.all((local >= lo[n, b]) & (local <= hi[n, b]), axis=1)
        counts[n] = inside.sum()
    return counts


def loop_kdtree(tree: cKDTree, points: np.ndarray, T: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per candidate: a cKDTree ball bounding its boxes, then the box test on the ball's points."""
    counts = np.zeros(T.shape[0], dtype=np.int64)
    for n in range(T.shape[0]):
        corners = np.stack([lo[n], hi[n]]).reshape(-1, 3)
        centre_local = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
        radius = float(np.linalg.norm(corners.max(axis=0) - centre_local))
        centre = T[n, :3, :3] @ centre_local + T[n, :3, 3]
        near = points[tree.query_ball_point(centre, radius * (1 + 1e-9))]
        local = (near - T[n, :3, 3]) @ T[n, :3, :3]
        inside = np.zeros(len(near), dtype=bool)
        for b in range(3):
            inside |= np.all((local >= lo[n, b]) & (local <= hi[n, b]), axis=1)
        counts[n] = inside.sum()
    return counts


def main(scene_name: str = DEFAULT_SCENE) -> None:
    print(f"os.cpu_count() = {os.cpu_count()}, load average = {os.getloadavg()[0]:.2f}")
    scene = load_any(scene_name)
    config = PlannerConfig()
    depth = filtered_depth(scene, config)
    context = prepare_context(scene, depth, config.features)
    contacts = contact_table(context, detect_edge_points(depth, scene.rgb, config.candidates))
    i, j = surviving_pairs(contacts, context, config.candidates)
    chosen = sample_indices(len(i), SAMPLE, seed=0)
    si, sj = i[chosen].astype(np.intp), j[chosen].astype(np.intp)
    xyz1, xyz2 = contacts.xyz[si], contacts.xyz[sj]
    T_base = top_down_poses(xyz1, xyz2)
    contacts_world = np.stack([xyz1, xyz2], axis=1)
    t_cloud, _, cloud = best_of(lambda: scene_cloud(context, config.sweep.cloud_stride))
    print(f"scene {scene.name}: {len(contacts)} edge points, {len(si):,} sampled pairs, "
          f"cloud {len(cloud):,} points (stride {config.sweep.cloud_stride}; built in {t_cloud * 1000:.1f} ms)")

    hand = config.sweep.hand
    t_fit, cpu_fit, fit = best_of(
        lambda: fit_hand(CloudIndex(cloud.points), T_base, contacts_world, context.table_z, config.sweep)
    )
    T, opening = fit.T_world_grasp, fit.opening

    def check():
        return swept_point_counts(CloudIndex(cloud.points), T, opening, hand, config.sweep.pregrasp_distance)

    t_check, cpu_check, counts = best_of(check)
    assert np.array_equal(counts, fit.swept_points), "the fit's count is the check's"

    subset = np.linspace(0, len(si) - 1, LOOP_SUBSET).astype(np.intp)
    lo, hi = hand_boxes(hand, opening[subset], config.sweep.pregrasp_distance)
    start = time.perf_counter()
    loop_a = loop_all_points(cloud.points, T[subset], lo, hi)
    t_loop_a = (time.perf_counter() - start) * len(si) / LOOP_SUBSET
    tree = cKDTree(cloud.points)
    start = time.perf_counter()
    loop_b = loop_kdtree(tree, cloud.points, T[subset], lo, hi)
    t_loop_b = (time.perf_counter() - start) * len(si) / LOOP_SUBSET
    assert np.array_equal(loop_a, counts[subset]) and np.array_equal(loop_b, counts[subset])

    print(f"\n1) swept-volume check, {len(si):,} grasps at their fitted opening "
          f"({(counts > 0).mean():.0%} meet the cloud; wall best of {REPEATS}, CPU all threads)")
    print(f"   vectorised (cKDTree gather, numpy box tests)      {t_check:7.3f} s  (CPU {cpu_check:.3f} s; "
          f"target <= {TARGET_CHECK_SECONDS} s: {'met' if t_check <= TARGET_CHECK_SECONDS else 'MISSED'}), "
          f"incl. building the trees")
    print(f"   loop (a) per candidate, all points, scaled        {t_loop_a:7.3f} s  -> {t_loop_a / t_check:6.1f}x")
    print(f"   loop (b) per candidate, cKDTree ball, scaled      {t_loop_b:7.3f} s  -> {t_loop_b / t_check:6.1f}x")
    print(f"   (loops timed on {LOOP_SUBSET} candidates; same counts as the vectorised check)")

    print(f"\n2) hand fit (depth, opening, check, margins)          {t_fit:7.3f} s  (CPU {cpu_fit:.3f} s)")

    def whole():
        grasps = grasps_for_pairs(context, contacts, si, sj, config)
        return grasps, grasps.order()

    t_plan, cpu_plan, (grasps, _) = best_of(whole)
    t_features, cpu_features, _ = best_of(lambda: pair_features(context, contacts, si, sj, config.gripper))
    threshold = edge_pairs.PARALLEL_MIN_PAIRS
    edge_pairs.PARALLEL_MIN_PAIRS = 10**9  # the same plan with the features and the fit one after the other
    try:
        t_serial, cpu_serial, (serial, _) = best_of(whole)
    finally:
        edge_pairs.PARALLEL_MIN_PAIRS = threshold
    assert np.array_equal(serial.features, grasps.features) and np.array_equal(serial.width, grasps.width)
    t_full, cpu_full, _ = best_of(lambda: plan(scene, config, seed=0), repeats=3)
    codes, n = np.unique(grasps.prefilter, return_counts=True)
    print("\n3) 10,000-pair plan: 42 features + hand fit + clearance + prefilter + heuristic rank")
    print(f"   after the per-scene preparation                  {t_plan:7.3f} s  (CPU {cpu_plan:.3f} s; "
          f"target <= {TARGET_PLAN_SECONDS} s: {'met' if t_plan <= TARGET_PLAN_SECONDS else 'MISSED'})")
    print(f"   the same, features and fit one after the other   {t_serial:7.3f} s  (CPU {cpu_serial:.3f} s) "
          f"-> the thread: {t_serial / t_plan:4.2f}x")
    print(f"   of which the 42 features alone                   {t_features:7.3f} s  (CPU {cpu_features:.3f} s); "
          f"the hand fit alone: 2) above")
    print(f"   plan() end to end (filter, edges, all-pair prefilter, the above)  {t_full:7.3f} s  (CPU {cpu_full:.3f} s)")
    print("   prefilter codes: " + ", ".join(f"{int(c)}: {k}" for c, k in zip(codes, n)))
    print(f"\nos.cpu_count() = {os.cpu_count()}, load average at the end = {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
