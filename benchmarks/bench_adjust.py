"""Benchmark of grasp adjustment (issue 15, seed 004): one local and one global adjustment.

In one run, on the near-field view of a generated single-object scene (the hand camera
at the pregrasp of the centre-point planner's grasp, 640 × 480 with the shipped noise):

1. preparing the view (table dropped, 3 mm voxels, normals, KD-tree);
2. one local and one global adjustment on the prepared view (targets: ≤ 50 ms, ≤ 0.5 s):
   the median and the minimum of ``--repeats`` runs;
3. the naive baseline, run once: the same search with the cost computed by the per-pose,
   per-point loop of ``core.planners.adjust.reference`` (``reference_costs``); both must
   choose the same pose.

Prints JSON with the figures, their ratios and ``os.cpu_count()``. Everything timed runs with
the BLAS pool limited to one thread (``threadpoolctl``): on a shared 2-core machine a second
OpenBLAS thread only waits for a core, and the search's matrices are far too small to gain
from it. The cost is one process, one thread, no KD-tree built inside the timed search (the
view's tree is built once, in ``prepare_s``). On a machine shared with other jobs the
wall-clock medians are still upper bounds (a process that gets 1/k of a core takes k times
longer); the CPU time of the process (``time.process_time``) and the wall minimum are the
closest to an idle machine, and the load average is printed beside them.

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_adjust.py [--repeats 21]`` (about 30 s idle).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from dataclasses import replace

import numpy as np

TARGET_LOCAL_S = 0.05  # issue 15
TARGET_GLOBAL_S = 0.5  # issue 15


def _view():
    from core.planners import get_planner
    from sim.hand_camera import pregrasp_pose, render_near_field
    from sim.scenegen import SceneGenConfig, generate_scene
    from sim.world import build_world

    scene = generate_scene(SceneGenConfig(kind="single"), seed=15, index=0)
    grasps = get_planner("centre_point").plan(scene)
    best = int(grasps.order()[0])
    T = grasps.T_world_grasp[best]
    with build_world(scene) as world:
        view = render_near_field(world, pregrasp_pose(T), seed=0)
    return scene, T, float(grasps.width[best]), view


def main() -> None:
    from threadpoolctl import threadpool_limits

    from sim.bullet import stdout_to_stderr

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    with stdout_to_stderr():
        scene, T, width, view = _view()
    with threadpool_limits(limits=1):
        report = _measure(scene, T, width, view, args.repeats)
    print(json.dumps(report, indent=2))


def _measure(scene, T, width, view, repeats: int) -> dict[str, object]:
    """The timings of :func:`main`, on one prepared view."""
    from core.grasps import GripperSpec
    from core.planners.adjust import AdjustConfig, adjust_on_cloud, box_model, prepare_cloud
    from core.planners.adjust.reference import reference_costs

    gripper = GripperSpec.panda()
    model = box_model(gripper)
    report: dict[str, object] = {"cpu_count": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2),
                                 "blas_threads": 1, "repeats": repeats,
                                 "scene": scene.name, "view_points": int(view.points_world.shape[0])}
    config = AdjustConfig()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        cloud = prepare_cloud(view.points_world, scene.table_z, config, "near-field view")
        times.append(time.perf_counter() - start)
    report["prepare_s"] = round(statistics.median(times), 4)
    report["cloud_points"] = len(cloud)
    for search, target in (("local", TARGET_LOCAL_S), ("global", TARGET_GLOBAL_S)):
        search_config = replace(config, search=search)
        runs, cpu, result = [], [], None
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            result = adjust_on_cloud(cloud, T, width, gripper, search_config, model)
            runs.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
        assert result is not None
        start, start_cpu = time.perf_counter(), time.process_time()
        naive_result = adjust_on_cloud(cloud, T, width, gripper, search_config, model, evaluate=reference_costs)
        naive, naive_cpu = time.perf_counter() - start, time.process_time() - start_cpu
        fast = statistics.median(runs)
        report[search] = {
            "median_s": round(fast, 4),
            "min_s": round(min(runs), 4),
            "cpu_median_s": round(statistics.median(cpu), 4),
            "poses_evaluated": result.evaluations,
            "status": result.status,
            "naive_loop_s": round(naive, 3),
            "naive_loop_cpu_s": round(naive_cpu, 3),
            "wall_p90_s": round(float(np.quantile(runs, 0.9)), 4),
            "speedup_median": round(naive / fast, 1),
            "speedup_cpu": round(naive_cpu / max(statistics.median(cpu), 1e-9), 1),
            "same_pose_as_naive": bool(np.allclose(result.T_adjusted, naive_result.T_adjusted, atol=1e-9)),
            "target": f"<= {target} s: wall median {fast:.3f} s {'met' if fast <= target else 'MISSED'}, "
                      f"CPU {statistics.median(cpu):.3f} s {'met' if statistics.median(cpu) <= target else 'MISSED'}",
        }
    report["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    return report


if __name__ == "__main__":
    main()
