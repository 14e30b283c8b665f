"""Measure issue 15 in simulation: adjustment (seed 004) and multi-capture depth (seed 003).

Two studies, each on generated scenes (``sim.scenegen.generate_scene``; random_urdfs 000-499
and named pybullet_data objects only), floating hand, the top-1 grasp of each planner
(prefilter-OK first, then the planner's own score), one attempt per scene:

- ``adjust``: each planner's top-1 run as planned, adjusted on the head camera's cloud
  (local), and adjusted on the near-field view from the hand (local and global), without
  and with execution noise (``--pose-noise``, RMS metres and degrees, drawn per scene).
  The noise moves the hand: the near-field view is taken from where the hand really is,
  the head-camera adjustment is computed on the planned pose and then suffers the noise.
- ``captures``: each planner on capture 0 alone (K = 1) and on K captures fused by the
  median, the mean and the mode (``core.captures``), executed without noise. ``--noise
  seed003`` (the default) draws each capture with seed 003's ±5 mm depth error (Fig. 18:
  σ = 2.5 mm, so that ±2σ = ±5 mm, on top of the shipped model's holes and outliers);
  ``--noise shipped`` uses the shipped model as it is (σ ≈ 1.5 mm at 0.7 m).
- ``spread``: seed 003 Fig. 18–19 — on one scene of each kind, the clean depth with
  ``--repeats`` independent sets of K captures (K = 1, 5, 10, 20), each set fused by each
  fusion: the per-pixel spread of the fused depth across the repeats (the reading's
  scatter over time), and its error against the clean depth. No simulation of grasps.

Writes ``<out>/<study>_attempts.csv`` and ``<out>/<study>_summary.json`` and prints the summary.

    nice -n 10 .venv/bin/python scripts/measure_adjust.py adjust --scenes 20 --out docs/eval/issue15
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

PLANNERS = ("edge_pairs", "centre_point")
FUSIONS = ("median", "mean", "mode")
SPREAD_COUNTS = (1, 5, 10, 20)  # seed 003 Fig. 18-19 shows one reading vs filtered ones; K as issue 15 asks
SEED003_SIGMA = 0.0025  # m: seed 003 §4.3 "the error was ± 5 mm", read as ±2σ


def capture_noise(name: str):
    """The sensor noise of each capture: ``seed003`` (σ = 2.5 mm flat) or ``shipped``."""
    from dataclasses import replace

    from core.sensor_noise import SensorNoiseConfig

    if name == "shipped":
        return SensorNoiseConfig()
    if name == "seed003":
        return replace(SensorNoiseConfig(), sigma_base=SEED003_SIGMA, sigma_quadratic=0.0)
    raise SystemExit(f"--noise: expected seed003 or shipped, got {name!r}")
KINDS = ("single", "packed", "pile")
SCENE_SEED = 15  # the studies' scene stream (the eval uses seed 0)


def top_index(grasps) -> int | None:
    from core.grasps import Prefilter

    if len(grasps) == 0:
        return None
    scores = np.where(np.isnan(grasps.scores), -np.inf, grasps.scores)
    order = np.lexsort((grasps.keys, -scores, grasps.prefilter != Prefilter.OK))
    return int(order[0])


def not_executable(grasps, i: int) -> str | None:
    from core.grasps import Prefilter

    if grasps.planner == "centre_point" and grasps.prefilter[i] != Prefilter.OK:
        from core.planners.centre_point import status_of

        return f"marked_{status_of(grasps)[i]}"
    return None


def execute(world, T, width) -> tuple[bool, str]:
    from sim.execute import execute_grasp

    outcome = execute_grasp(world, T, float(width), mode="floating", seed=0)
    return bool(outcome.success), str(outcome.reason)


def adjust_rows(kind: str, index: int, pose_noise: tuple[float, float], camera_px: tuple[int, int]) -> list[dict]:
    from core.planners import get_planner
    from core.planners.adjust import AdjustStage
    from core.transforms import make_transform
    from sim.bullet import stdout_to_stderr
    from sim.hand_camera import HandCameraConfig, adjust_near_field
    from sim.objects import is_held_out
    from sim.perturb import PerturbationConfig, sample_perturbation
    from sim.scenegen import SceneGenConfig, generate_scene
    from sim.world import build_world

    rows = []
    with stdout_to_stderr():
        scene = generate_scene(SceneGenConfig(kind=kind), seed=SCENE_SEED, index=index)
        assert not any(is_held_out(o.urdf) for o in scene.objects)
        camera = HandCameraConfig(width=camera_px[0], height=camera_px[1])
        noise_config = PerturbationConfig(position_rms=pose_noise[0], angle_rms=float(np.deg2rad(pose_noise[1])), friction_range=(1.0, 1.0))
        noise = sample_perturbation(np.random.default_rng([SCENE_SEED, index, KINDS.index(kind)]), noise_config).T_grasp_perturbed
        with build_world(scene) as world:
            for planner_name in PLANNERS:
                started = time.perf_counter()
                grasps = get_planner(planner_name).plan(scene, seed=0)
                plan_s = time.perf_counter() - started
                i = top_index(grasps)
                base = {"kind": kind, "index": index, "scene": scene.name, "planner": planner_name, "plan_s": round(plan_s, 3)}
                if i is None or not_executable(grasps, i):
                    reason = "no_candidates" if i is None else not_executable(grasps, i)
                    for noisy in (False, True):
                        for variant in ("none", "head_local", "near_local", "near_global"):
                            rows.append({**base, "noise": noisy, "variant": variant, "success": False, "reason": reason,
                                         "adjust_status": "", "adjust_s": 0.0, "shift_mm": 0.0})
                    continue
                T, width = grasps.T_world_grasp[i], float(grasps.width[i])
                stage = AdjustStage("local", limit=None)
                one = grasps.subset([i])
                started = time.perf_counter()
                head, head_results = stage.adjust(scene, one)
                head_s = time.perf_counter() - started
                head_status = next(iter(head_results.values())).status
                for noisy in (False, True):
                    P = noise if noisy else make_transform()
                    T_exec = T @ P
                    ok, reason = execute(world, T_exec, width)
                    rows.append({**base, "noise": noisy, "variant": "none", "success": ok, "reason": reason,
                                 "adjust_status": "", "adjust_s": 0.0, "shift_mm": 0.0})
                    T_head = head.T_world_grasp[0] @ P
                    ok, reason = execute(world, T_head, float(head.width[0]))
                    rows.append({**base, "noise": noisy, "variant": "head_local", "success": ok, "reason": reason,
                                 "adjust_status": head_status, "adjust_s": round(head_s, 3),
                                 "shift_mm": round(1000 * float(np.linalg.norm(head.T_world_grasp[0][:3, 3] - T[:3, 3])), 2)})
                    for search in ("local", "global"):
                        started = time.perf_counter()
                        result, _ = adjust_near_field(world, T_exec, width, search, camera=camera, seed=index)
                        near_s = time.perf_counter() - started
                        ok, reason = execute(world, result.T_adjusted, result.width)
                        rows.append({**base, "noise": noisy, "variant": f"near_{search}", "success": ok, "reason": reason,
                                     "adjust_status": result.status, "adjust_s": round(near_s, 3),
                                     "shift_mm": round(1000 * float(np.linalg.norm(result.T_adjusted[:3, 3] - T_exec[:3, 3])), 2)})
    return rows


def capture_rows(kind: str, index: int, count: int, noise_name: str = "seed003") -> list[dict]:
    from core.captures import fuse_captures
    from core.planners import get_planner
    from sim.bullet import stdout_to_stderr
    from sim.captures import render_captures
    from sim.scenegen import SceneGenConfig, generate_scene
    from sim.world import build_world

    rows = []
    with stdout_to_stderr():
        scene = generate_scene(SceneGenConfig(kind=kind), seed=SCENE_SEED, index=index)
        captures = render_captures(scene, count, capture_noise(noise_name), seed=index)
        depths = {"K1": captures[0], **{f"K{count}_{fusion}": fuse_captures(captures, fusion) for fusion in FUSIONS}}
        with build_world(scene) as world:
            for planner_name in PLANNERS:
                for variant, depth in depths.items():
                    grasps = get_planner(planner_name).plan(scene.with_depth(depth), seed=0)
                    i = top_index(grasps)
                    base = {"kind": kind, "index": index, "scene": scene.name, "planner": planner_name, "variant": variant}
                    if i is None or not_executable(grasps, i):
                        rows.append({**base, "success": False, "reason": "no_candidates" if i is None else not_executable(grasps, i)})
                        continue
                    ok, reason = execute(world, grasps.T_world_grasp[i], grasps.width[i])
                    rows.append({**base, "success": ok, "reason": reason})
    return rows


def spread_rows(kind: str, repeats: int, noise_name: str) -> list[dict]:
    """Per K and fusion: the per-pixel spread across ``repeats`` fused maps and the error against the clean depth."""
    from core.captures import fuse_captures
    from sim.bullet import stdout_to_stderr
    from sim.captures import noisy_captures, render_clean_depth
    from sim.scenegen import SceneGenConfig, generate_scene

    with stdout_to_stderr():
        scene = generate_scene(SceneGenConfig(kind=kind), seed=SCENE_SEED, index=0)
        clean = render_clean_depth(scene)
    fx, noise = float(scene.K[0, 0]), capture_noise(noise_name)
    on_objects = np.isfinite(clean) & (scene.segmentation > 0) if scene.segmentation is not None else np.isfinite(clean)
    rows = []
    for count in SPREAD_COUNTS:
        for fusion in FUSIONS if count > 1 else ("none",):
            fused = np.stack([
                noisy_captures(clean, fx, count, noise, seed=1000 * repeat + count)[0] if count == 1
                else fuse_captures(noisy_captures(clean, fx, count, noise, seed=1000 * repeat + count), fusion)
                for repeat in range(repeats)
            ])  # (repeats, H, W)
            valid = on_objects & np.all(np.isfinite(fused), axis=0)
            values = fused[:, valid]
            spread = values.std(axis=0)
            half_range = (values.max(axis=0) - values.min(axis=0)) / 2.0
            error = np.abs(values - clean[valid]).ravel()
            rows.append({
                "kind": kind, "scene": scene.name, "K": count, "fusion": fusion, "pixels": int(valid.sum()),
                "valid_fraction": round(float(valid.sum() / max(on_objects.sum(), 1)), 4),
                "spread_mm_median": round(1000 * float(np.median(spread)), 3),
                "half_range_mm_median": round(1000 * float(np.median(half_range)), 3),
                "half_range_mm_p95": round(1000 * float(np.quantile(half_range, 0.95)), 3),
                "error_mm_median": round(1000 * float(np.median(error)), 3),
                "error_mm_p99": round(1000 * float(np.quantile(error, 0.99)), 3),
            })
            print(f"{kind} K={count} {fusion}: spread {rows[-1]['spread_mm_median']} mm", file=sys.stderr)
    return rows


def summarize(rows: list[dict], keys: tuple[str, ...]) -> list[dict]:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        groups[tuple(row[k] for k in keys)].append(row)
    table = []
    for key, members in sorted(groups.items(), key=lambda kv: tuple(str(v) for v in kv[0])):
        reasons: dict[str, int] = defaultdict(int)
        for m in members:
            reasons[str(m["reason"])] += 1
        successes = sum(bool(m["success"]) for m in members)
        table.append({**dict(zip(keys, key)), "attempts": len(members), "successes": successes,
                      "success_rate": round(successes / len(members), 4), "reasons": dict(sorted(reasons.items()))})
    return table


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", choices=("adjust", "captures", "spread"))
    parser.add_argument("--scenes", type=int, default=20, help="scenes per kind")
    parser.add_argument("--kinds", default=",".join(KINDS))
    parser.add_argument("--pose-noise", default="0.005,5", help="RMS metres,degrees of the execution noise")
    parser.add_argument("--captures", type=int, default=10)
    parser.add_argument("--noise", default="seed003", help="captures/spread: seed003 (±5 mm) or shipped")
    parser.add_argument("--repeats", type=int, default=8, help="spread: independent sets of captures per K")
    parser.add_argument("--camera", default="320x240", help="hand camera WxH (the seed's is 640x480)")
    parser.add_argument("--out", type=Path, default=Path("docs/eval/issue15"))
    args = parser.parse_args()
    kinds = tuple(args.kinds.split(","))
    position, angle = (float(v) for v in args.pose_noise.split(","))
    camera = tuple(int(v) for v in args.camera.split("x"))
    rows: list[dict] = []
    started = time.perf_counter()
    if args.study == "spread":
        for kind in kinds:
            rows += spread_rows(kind, args.repeats, args.noise)
        args.out.mkdir(parents=True, exist_ok=True)
        summary = {"study": "spread", "noise": args.noise, "repeats": args.repeats, "seed": SCENE_SEED, "rows": rows}
        (args.out / f"spread_{args.noise}.json").write_text(json.dumps(summary, indent=1))
        print(json.dumps(rows, indent=1))
        return 0
    for kind in kinds:
        for index in range(args.scenes):
            if args.study == "adjust":
                rows += adjust_rows(kind, index, (position, angle), camera)  # type: ignore[arg-type]
            else:
                rows += capture_rows(kind, index, args.captures, args.noise)
            print(f"{kind} {index + 1}/{args.scenes} ({time.perf_counter() - started:.0f} s)", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / f"{args.study}_attempts.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    keys = ("kind", "planner", "noise", "variant") if args.study == "adjust" else ("kind", "planner", "variant")
    summary = {"study": args.study, "scenes_per_kind": args.scenes, "kinds": kinds, "seed": SCENE_SEED,
               "mode": "floating", "pose_noise_rms_m_deg": [position, angle] if args.study == "adjust" else None,
               "hand_camera_px": list(camera) if args.study == "adjust" else None,
               "captures": args.captures if args.study == "captures" else None,
               "capture_noise": args.noise if args.study == "captures" else None,
               "cells": summarize(rows, keys), "overall": summarize(rows, keys[1:])}
    (args.out / f"{args.study}_summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary["overall"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
