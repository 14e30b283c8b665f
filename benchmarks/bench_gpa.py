"""Benchmark of the GPA planners (issue 14, seed 000 §3): planning time per shipped scene.

In one run, on every shipped scene (``static_scenes/``):

1. each GPA planner (``gpa``: the decision flow; ``suction``, ``three_finger``,
   ``cluster``, ``bbox``: one mode on every object) and, beside them, the edge-pair
   planner (seed 001) at its default sample: the median and the minimum of
   ``--repeats`` runs, and the CPU time of the process per run;
2. the naive baseline of the GPA decision: the same flow with one scikit-learn DBSCAN
   call per object and pass (what ``core.planners.gpa.clustering.dbscan_groups`` batches
   into one call); both must give the same candidate keys.

Target (issue 14): the whole GPA decision in at most 1 s per shipped scene on 2 cores.
Prints JSON with the figures, the ratios (GPA / edge pairs, naive / batched) and
``os.cpu_count()``. On a machine shared with other jobs the wall-clock medians are upper
bounds; the minimum and the CPU time are the closest to an idle machine.

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_gpa.py [--repeats 3] [--scenes pile_000,...]``
(about a minute with 3 repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager

import numpy as np

TARGET_DECISION_S = 1.0  # issue 14: the whole GPA decision per shipped scene on 2 cores
GPA_NAMES = ("gpa", "suction", "three_finger", "cluster", "bbox")
BASELINE = "edge_pairs"


def _timed(run: Callable[[], object], repeats: int) -> dict[str, float]:
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        run()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return {"median_s": round(statistics.median(walls), 4), "min_s": round(min(walls), 4),
            "cpu_s": round(statistics.median(cpus), 4)}


def naive_dbscan_groups(groups: Sequence[np.ndarray], eps: float, min_samples: int) -> list[np.ndarray]:
    """One ``sklearn.cluster.DBSCAN`` call per cloud (the unbatched baseline)."""
    from sklearn.cluster import DBSCAN

    return [
        DBSCAN(eps=eps, min_samples=min_samples).fit_predict(g).astype(np.int64) if len(g) else np.zeros(0, np.int64)
        for g in groups
    ]


@contextmanager
def _naive_clustering():
    """The GPA modules call ``naive_dbscan_groups`` instead of the batched one."""
    import core.planners.gpa.order as order
    import core.planners.gpa.surfaces as surfaces

    saved = order.dbscan_groups, surfaces.dbscan_groups
    order.dbscan_groups = surfaces.dbscan_groups = naive_dbscan_groups
    try:
        yield
    finally:
        order.dbscan_groups, surfaces.dbscan_groups = saved


def main() -> None:
    from core.planners import get_planner
    from core.scene_io import load_scene, shipped_scene_names, static_scenes_dir

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenes", default="", help="comma-separated shipped scene names (default: all)")
    args = parser.parse_args()
    names = [n for n in args.scenes.split(",") if n] or shipped_scene_names()
    planners = {name: get_planner(name) for name in (*GPA_NAMES, BASELINE)}
    rows = []
    for name in names:
        scene = load_scene(static_scenes_dir() / name)
        planners["gpa"].plan(scene)  # warm the imports and caches
        row: dict[str, object] = {"scene": name}
        for planner_name, planner in planners.items():
            row[planner_name] = _timed(lambda p=planner, s=scene: p.plan(s), args.repeats)
        batched_keys = list(planners["gpa"].plan(scene).keys)
        with _naive_clustering():
            row["gpa_naive_dbscan"] = _timed(lambda s=scene: planners["gpa"].plan(s), args.repeats)
            naive_keys = list(planners["gpa"].plan(scene).keys)
        row["same_keys_as_naive"] = batched_keys == naive_keys
        row["n_gpa_candidates"] = len(batched_keys)
        row["gpa_over_edge_pairs"] = round(row["gpa"]["median_s"] / row[BASELINE]["median_s"], 3)
        row["naive_over_batched"] = round(row["gpa_naive_dbscan"]["median_s"] / row["gpa"]["median_s"], 3)
        rows.append(row)
        print(f"{name}: gpa {row['gpa']['median_s']:.3f} s (min {row['gpa']['min_s']:.3f}, "
              f"cpu {row['gpa']['cpu_s']:.3f}), naive {row['gpa_naive_dbscan']['median_s']:.3f} s, "
              f"edge pairs {row[BASELINE]['median_s']:.3f} s", flush=True)
    worst = max(rows, key=lambda r: r["gpa"]["min_s"])
    summary = {
        "cpu_count": os.cpu_count(),
        "repeats": args.repeats,
        "target_decision_s": TARGET_DECISION_S,
        "worst_scene": worst["scene"],
        "worst_gpa_min_s": worst["gpa"]["min_s"],
        "worst_gpa_median_s": max(r["gpa"]["median_s"] for r in rows),
        "within_target_min": all(r["gpa"]["min_s"] <= TARGET_DECISION_S for r in rows),
        "within_target_median": all(r["gpa"]["median_s"] <= TARGET_DECISION_S for r in rows),
        "mean_gpa_over_edge_pairs": round(float(np.mean([r["gpa_over_edge_pairs"] for r in rows])), 3),
        "mean_naive_over_batched": round(float(np.mean([r["naive_over_batched"] for r in rows])), 3),
        "all_same_keys_as_naive": all(r["same_keys_as_naive"] for r in rows),
        "scenes": rows,
    }
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
