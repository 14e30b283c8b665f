"""Benchmark of the hand's swept-volume check and the hand fit (issue 11 §1), side by side in one run.

On a shipped pile (``pile_000`` by default), for a seeded sample of 10,000 pairs:

1. the swept-volume check (``core.sweep.swept_point_counts``: cloud points inside
   the two fingers and the palm swept from the pre-grasp to the grasp) for all
   10,000 fitted grasps at once (target <= 0.2 s), against two per-candidate Python
   loops measured in the same run on a subset and scaled: (a) every cloud point
   transformed into each grasp frame and tested against the boxes, (b) a cKDTree
   ball around each candidate, then the box test; both must give the same counts;
2. the hand fit (``core.hand_fit.fit_hand``: depth, opening and the check), in two
   threads (``workers=2``) against one;
3. a whole 10,000-pair plan after the per-scene preparation: the 42 features, the
   hand fit, the clearance features, the prefilter and the heuristic ranking with
   the rank order (``grasps_for_pairs`` + ``GraspSet.order``; target <= 0.35 s), as
   ``plan`` runs it (the features in a thread beside the hand fit in two), against
   the layout it replaces (the features beside the fit in one thread) and the plan
   with everything one after the other, all in the same run; the 42 features alone;
   and ``plan`` end to end. Every layout gives the same candidates (asserted).

Wall times are the best of a few runs; CPU times (all threads, the least of the same
runs) are printed beside them because the machine is shared. Two fixed numpy workloads
timed at the start and the end show the machine's own speed, in cache and on fresh
memory (on the shared 2-core VM both were seen to change by 2x within minutes at the
same load, the plan with them). Variants compared with each other run in turns (one
of each per round), so a change of the machine's speed during the run falls on all of
them. Prints os.cpu_count() and the load.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [SCENE]``.
"""

from __future__ import annotations

import os
import sys
import time
from functools import partial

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
PLAN_REPEATS = 9  # best of, for the plan layouts (the figure of the target)


def timed(function) -> tuple[float, float, object]:
    """Wall time, CPU time (all threads) and result of one run."""
    start, cpu = time.perf_counter(), time.process_time()
    result = function()
    return time.perf_counter() - start, time.process_time() - cpu, result


def best_of(function, repeats: int = REPEATS) -> tuple[float, float, object]:
    """Best wall time, the least CPU time of the runs (on a loaded machine the two are
    often different runs), and the last result."""
    return in_turns({"only": function}, repeats)["only"]


def in_turns(functions: dict[str, object], repeats: int = REPEATS) -> dict[str, tuple[float, float, object]]:
    """:func:`best_of` for several functions run in turns (one of each per round)."""
    best = {name: (np.inf, np.inf, None) for name in functions}
    for _ in range(repeats):
        for name, function in functions.items():
            wall, cpu, result = timed(function)
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu), result)
    return best


def reference_ms() -> tuple[float, float]:
    """CPU ms of two fixed numpy workloads (the best of 3 each): in cache (numpy sin of
    10 M values) and on fresh memory (20 new 32 MB arrays filled): the machine's speed."""
    values = np.random.default_rng(0).random(20_000)

    def in_cache() -> None:
        for _ in range(500):
            np.sin(values)

    def fresh_memory() -> None:
        for _ in range(20):
            np.empty(4_000_000).fill(1.0)

    return 1000 * best_of(in_cache, repeats=3)[1], 1000 * best_of(fresh_memory, repeats=3)[1]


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
    print(f"os.cpu_count() = {os.cpu_count()}, load average = {os.getloadavg()[0]:.2f}, "
          "machine speed references: in cache %.0f ms, fresh memory %.0f ms" % reference_ms())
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
    def fit_with(workers: int):  # a fresh index each run: its trees are built in the time
        return fit_hand(CloudIndex(cloud.points), T_base, contacts_world, context.table_z, config.sweep, workers=workers)

    fits = in_turns({workers: partial(fit_with, workers) for workers in (1, edge_pairs.FIT_WORKERS)})
    (t_fit1, cpu_fit1, fit), (t_fit, cpu_fit, fit_split) = fits[1], fits[edge_pairs.FIT_WORKERS]
    assert all(np.array_equal(getattr(fit, f), getattr(fit_split, f)) for f in ("T_world_grasp", "opening", "swept_points"))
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

    print(f"\n2) hand fit (depth, opening, check, margins), in {edge_pairs.FIT_WORKERS} threads  {t_fit:7.3f} s  "
          f"(CPU {cpu_fit:.3f} s)")
    print(f"   the same in one thread                           {t_fit1:7.3f} s  (CPU {cpu_fit1:.3f} s) "
          f"-> {t_fit1 / t_fit:4.2f}x")

    def whole(fit_workers: int = edge_pairs.FIT_WORKERS, min_pairs: int = edge_pairs.PARALLEL_MIN_PAIRS):
        saved = edge_pairs.FIT_WORKERS, edge_pairs.PARALLEL_MIN_PAIRS
        edge_pairs.FIT_WORKERS, edge_pairs.PARALLEL_MIN_PAIRS = fit_workers, min_pairs
        try:
            grasps = grasps_for_pairs(context, contacts, si, sj, config)
            return grasps, grasps.order()
        finally:
            edge_pairs.FIT_WORKERS, edge_pairs.PARALLEL_MIN_PAIRS = saved

    load_before = os.getloadavg()[0]
    plans = in_turns({
        "plan": whole,
        "fit in one thread": partial(whole, fit_workers=1),  # the layout before this one
        "serial": partial(whole, min_pairs=10**9),  # the features, then the fit, one thread
    }, PLAN_REPEATS)
    load_after = os.getloadavg()[0]
    t_plan, cpu_plan, (grasps, order) = plans["plan"]
    t_one, cpu_one, (one, one_order) = plans["fit in one thread"]
    t_serial, cpu_serial, (serial, serial_order) = plans["serial"]
    for other, other_order in ((one, one_order), (serial, serial_order)):
        assert np.array_equal(other.features, grasps.features) and np.array_equal(other.width, grasps.width)
        assert np.array_equal(other.T_world_grasp, grasps.T_world_grasp) and np.array_equal(other_order, order)
    t_features, cpu_features, _ = best_of(lambda: pair_features(context, contacts, si, sj, config.gripper))
    t_full, cpu_full, _ = best_of(lambda: plan(scene, config, seed=0), repeats=3)
    codes, n = np.unique(grasps.prefilter, return_counts=True)
    print(f"\n3) 10,000-pair plan: 42 features + hand fit + clearance + prefilter + heuristic rank "
          f"(best of {PLAN_REPEATS}, in turns; load {load_before:.2f} -> {load_after:.2f})")
    print(f"   after the per-scene preparation                  {t_plan:7.3f} s  (CPU {cpu_plan:.3f} s; "
          f"target <= {TARGET_PLAN_SECONDS} s: {'met' if t_plan <= TARGET_PLAN_SECONDS else 'MISSED'})")
    print(f"     (the features in a thread beside the hand fit in {edge_pairs.FIT_WORKERS})")
    print(f"   the layout it replaces: the fit in one thread    {t_one:7.3f} s  (CPU {cpu_one:.3f} s) "
          f"-> {t_one / t_plan:4.2f}x")
    print(f"   everything one after the other                   {t_serial:7.3f} s  (CPU {cpu_serial:.3f} s) "
          f"-> {t_serial / t_plan:4.2f}x")
    print(f"   of which the 42 features alone                   {t_features:7.3f} s  (CPU {cpu_features:.3f} s); "
          f"the hand fit alone: 2) above")
    print(f"   plan() end to end (filter, edges, all-pair prefilter, the above)  {t_full:7.3f} s  (CPU {cpu_full:.3f} s)")
    print("   prefilter codes: " + ", ".join(f"{int(c)}: {k}" for c, k in zip(codes, n)))
    print(f"\nos.cpu_count() = {os.cpu_count()}, load average at the end = {os.getloadavg()[0]:.2f}, "
          "machine speed references: in cache %.0f ms, fresh memory %.0f ms" % reference_ms())


if __name__ == "__main__":
    main(*sys.argv[1:2])
