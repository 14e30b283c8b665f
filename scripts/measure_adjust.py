"""Measure issue 15 in simulation: adjustment (seed 004) and multi-capture depth (seed 003).

Two studies, each on generated scenes (``sim.scenegen.generate_scene``; random_urdfs 000-499
and named pybullet_data objects only), floating hand, the top-1 grasp of each planner
(prefilter-OK first, then the planner's own score), one attempt per scene:

- ``adjust``: each planner's top-1 run as planned, adjusted on the head camera's cloud
  (local), and adjusted on the near-field view from the hand (local and global), without
  and with execution noise (``--pose-noise``, RMS metres and degrees, drawn per scene).
  The noise moves the hand: the near-field view is taken from where the hand really is,
  the head-camera adjustment is computed on the planned pose and then suffers the noise.
- ``teabox``: seed 004's experiment 2 (top): a long box (pybullet_data's jenga block,
  15 × 5 × 3 cm, a tea box that fits the Panda's 8 cm) lies flat in a random orientation
  (0–360°) with its centre within ±5 cm of the gripper's centreline; the hand starts at one
  fixed top-down pose (closing along world y). Run as it is, after a local adjustment on the
  hand camera, and as the seed does: a global search, then a local one from the pregrasp
  of the global result, then the grasp.
- ``captures``: each planner on capture 0 alone (K = 1) and on K captures fused by the
  median, the mean and the mode (``core.captures``), executed without noise. ``--noise
  seed003`` (the default) draws each capture with seed 003's ±5 mm depth error (Fig. 18:
  σ = 2.5 mm, so that ±2σ = ±5 mm, on top of the shipped model's holes and outliers);
  ``--noise shipped`` uses the shipped model as it is (σ ≈ 1.5 mm at 0.7 m).
- ``pose``: seed 003's "object pose evaluation is correct" (Tables 1–2): the centre-point
  planner on the clean depth is the reference; on capture 0 alone and on K captures fused,
  each segment's plane normal and centre are compared with the reference's (matched by the
  nearest centre within 2 cm). A pose is correct when the normal is within
  ``POSE_ANGLE_DEG`` and the centre within ``POSE_CENTRE_MM`` of the reference. No grasps run.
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
POSE_ANGLE_DEG = 5.0  # ours: a 5° tilt error moves a 3 cm jaw's tip by about 3 mm
POSE_CENTRE_MM = 5.0  # ours: the seed's ±5 mm
POSE_MATCH_M = 0.02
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


MODE = {"robot": "floating"}  # set by --mode: the floating hand or the full Panda arm


def execute(world, T, width) -> tuple[bool, str]:
    from sim.execute import execute_grasp

    outcome = execute_grasp(world, T, float(width), mode=MODE["robot"], seed=0)
    return bool(outcome.success), str(outcome.reason)


def wilson(successes: int, attempts: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate (sensible at 0 and n, unlike ± 1.96·√(p(1−p)/n))."""
    if attempts == 0:
        return (0.0, 1.0)
    p = successes / attempts
    centre = (p + z * z / (2 * attempts)) / (1 + z * z / attempts)
    half = z * np.sqrt(p * (1 - p) / attempts + z * z / (4 * attempts * attempts)) / (1 + z * z / attempts)
    return (max(0.0, float(centre - half)), min(1.0, float(centre + half)))


ADJUST_VARIANTS = ("none", "head_local", "near_local", "near_global")


def adjust_rows(kind: str, index: int, pose_noise: tuple[float, float], camera_px: tuple[int, int],
                planners: tuple[str, ...] = PLANNERS, variants: tuple[str, ...] = ADJUST_VARIANTS,
                noises: tuple[bool, ...] = (False, True)) -> list[dict]:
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
            for planner_name in planners:
                started = time.perf_counter()
                grasps = get_planner(planner_name).plan(scene, seed=0)
                plan_s = time.perf_counter() - started
                i = top_index(grasps)
                base = {"kind": kind, "index": index, "scene": scene.name, "planner": planner_name, "mode": MODE["robot"],
                        "plan_s": round(plan_s, 3)}
                if i is None or not_executable(grasps, i):
                    reason = "no_candidates" if i is None else not_executable(grasps, i)
                    for noisy in noises:
                        for variant in variants:
                            rows.append({**base, "noise": noisy, "variant": variant, "success": False, "reason": reason,
                                         "adjust_status": "", "adjust_s": 0.0, "shift_mm": 0.0})
                    continue
                T, width = grasps.T_world_grasp[i], float(grasps.width[i])
                if "head_local" in variants:
                    stage = AdjustStage("local", limit=None)
                    started = time.perf_counter()
                    head, head_results = stage.adjust(scene, grasps.subset([i]))
                    head_s = time.perf_counter() - started
                    head_status = next(iter(head_results.values())).status
                for noisy in noises:
                    P = noise if noisy else make_transform()
                    T_exec = T @ P
                    if "none" in variants:
                        ok, reason = execute(world, T_exec, width)
                        rows.append({**base, "noise": noisy, "variant": "none", "success": ok, "reason": reason,
                                     "adjust_status": "", "adjust_s": 0.0, "shift_mm": 0.0})
                    if "head_local" in variants:
                        T_head = head.T_world_grasp[0] @ P
                        ok, reason = execute(world, T_head, float(head.width[0]))
                        rows.append({**base, "noise": noisy, "variant": "head_local", "success": ok, "reason": reason,
                                     "adjust_status": head_status, "adjust_s": round(head_s, 3),
                                     "shift_mm": round(1000 * float(np.linalg.norm(head.T_world_grasp[0][:3, 3] - T[:3, 3])), 2)})
                    for search in ("local", "global"):
                        if f"near_{search}" not in variants:
                            continue
                        started = time.perf_counter()
                        result, _ = adjust_near_field(world, T_exec, width, search, camera=camera, seed=index)
                        near_s = time.perf_counter() - started
                        ok, reason = execute(world, result.T_adjusted, result.width)
                        rows.append({**base, "noise": noisy, "variant": f"near_{search}", "success": ok, "reason": reason,
                                     "adjust_status": result.status, "adjust_s": round(near_s, 3),
                                     "shift_mm": round(1000 * float(np.linalg.norm(result.T_adjusted[:3, 3] - T_exec[:3, 3])), 2)})
    return rows


def capture_rows(kind: str, index: int, count: int, noise_name: str = "seed003", fusions: tuple[str, ...] = FUSIONS) -> list[dict]:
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
        depths = {"K1": captures[0], **{f"K{count}_{fusion}": fuse_captures(captures, fusion) for fusion in fusions}}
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


def pose_rows(kind: str, index: int, count: int, noise_name: str) -> list[dict]:
    """Per segment and variant: the centre-point pose's normal and centre error against the clean depth's."""
    from core.captures import fuse_captures
    from core.planners.centre_point import plan_centre_points
    from sim.bullet import stdout_to_stderr
    from sim.captures import noisy_captures, render_clean_depth
    from sim.scenegen import SceneGenConfig, generate_scene

    with stdout_to_stderr():
        scene = generate_scene(SceneGenConfig(kind=kind), seed=SCENE_SEED, index=index)
        clean = render_clean_depth(scene)
    captures = noisy_captures(clean, float(scene.K[0, 0]), count, capture_noise(noise_name), seed=index)
    _, reference = plan_centre_points(scene.with_depth(clean))
    variants = {"K1": captures[0], **{f"K{count}_{fusion}": fuse_captures(captures, fusion) for fusion in FUSIONS}}
    rows = []
    for variant, depth in variants.items():
        _, details = plan_centre_points(scene.with_depth(depth))
        centres = np.array([d.centre for d in details]).reshape(-1, 3)
        for ref in reference:
            if ref.status != "ok":
                continue
            row = {"kind": kind, "index": index, "scene": scene.name, "variant": variant}
            distance = np.linalg.norm(centres - ref.centre, axis=1) if len(centres) else np.array([np.inf])
            nearest = int(np.argmin(distance))
            if distance[nearest] > POSE_MATCH_M:
                rows.append({**row, "matched": False, "angle_deg": "", "centre_mm": "", "correct": False})
                continue
            found = details[nearest]
            angle = float(np.degrees(np.arccos(np.clip(abs(found.normal @ ref.normal), -1.0, 1.0))))
            centre_mm = 1000.0 * float(distance[nearest])
            correct = found.status == "ok" and angle <= POSE_ANGLE_DEG and centre_mm <= POSE_CENTRE_MM
            rows.append({**row, "matched": True, "angle_deg": round(angle, 3), "centre_mm": round(centre_mm, 3),
                         "correct": correct})
    return rows


def pose_summary(rows: list[dict]) -> list[dict]:
    """Per kind and variant (and over all): segments, poses correct, median and 90th-percentile errors."""
    table = []
    for kind in [*sorted({r["kind"] for r in rows}), "all"]:
        for variant in sorted({r["variant"] for r in rows}, key=lambda v: (v != "K1", v)):
            members = [r for r in rows if r["variant"] == variant and kind in ("all", r["kind"])]
            angles = np.array([r["angle_deg"] for r in members if r["matched"]], dtype=float)
            centres = np.array([r["centre_mm"] for r in members if r["matched"]], dtype=float)
            correct = sum(bool(r["correct"]) for r in members)
            table.append({
                "kind": kind, "variant": variant, "segments": len(members), "correct": correct,
                "correct_rate": round(correct / max(len(members), 1), 4),
                "angle_deg_median": round(float(np.median(angles)), 3) if angles.size else None,
                "angle_deg_p90": round(float(np.quantile(angles, 0.9)), 3) if angles.size else None,
                "centre_mm_median": round(float(np.median(centres)), 3) if centres.size else None,
                "centre_mm_p90": round(float(np.quantile(centres, 0.9)), 3) if centres.size else None,
            })
    return table


TEABOX_URDF = "pybullet_data:jenga/jenga.urdf"  # 0.15 x 0.05 x 0.03 m at scale 1
TEABOX_HALF_HEIGHT = 0.015  # m
TEABOX_OFFSET = 0.05  # m: seed 004 "centroid within ± 5 cm of the gripper's centerline"


def teabox_rows(trial: int, camera_px: tuple[int, int]) -> list[dict]:
    """One placement of the box: the fixed top-down grasp as it is, locally adjusted, and global then local."""
    from core.scene import Scene, SceneObject
    from core.transforms import make_transform
    from sim.bullet import stdout_to_stderr
    from sim.hand_camera import HandCameraConfig, adjust_near_field
    from sim.world import build_world

    rng = np.random.default_rng([SCENE_SEED, 4, trial])
    yaw = float(rng.uniform(0.0, 2.0 * np.pi))
    dx, dy = (float(v) for v in rng.uniform(-TEABOX_OFFSET, TEABOX_OFFSET, size=2))
    c, s_ = np.cos(yaw), np.sin(yaw)
    T_world_obj = make_transform(R=[[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]], t=[dx, dy, TEABOX_HALF_HEIGHT])
    scene = Scene(name=f"teabox_{trial:02d}", rgb=np.zeros((8, 8, 3), np.uint8), depth=np.ones((8, 8), np.float32),
                  K=np.array([[8.0, 0, 4], [0, 8.0, 4], [0, 0, 1]]), T_world_cam=make_transform(t=[0, 0, 0.6]),
                  objects=(SceneObject(1, TEABOX_URDF, 1.0, T_world_obj),))
    T_fixed = make_transform(R=np.diag([1.0, -1.0, -1.0]), t=[0.0, 0.0, TEABOX_HALF_HEIGHT])
    camera = HandCameraConfig(width=camera_px[0], height=camera_px[1])
    base = {"trial": trial, "yaw_deg": round(float(np.degrees(yaw)), 2), "offset_mm": round(1000 * float(np.hypot(dx, dy)), 1)}
    rows = []
    with stdout_to_stderr(), build_world(scene) as world:
        ok, reason = execute(world, T_fixed, 0.08)
        rows.append({**base, "variant": "none", "success": ok, "reason": reason, "shift_mm": 0.0})
        local, _ = adjust_near_field(world, T_fixed, 0.08, "local", camera=camera, seed=trial)
        ok, reason = execute(world, local.T_adjusted, local.width)
        rows.append({**base, "variant": "local", "success": ok, "reason": reason,
                     "shift_mm": round(1000 * float(np.linalg.norm(local.T_adjusted[:3, 3] - T_fixed[:3, 3])), 1)})
        first, _ = adjust_near_field(world, T_fixed, 0.08, "global", camera=camera, seed=trial)
        second, _ = adjust_near_field(world, first.T_adjusted, first.width, "local", camera=camera, seed=trial + 1000)
        ok, reason = execute(world, second.T_adjusted, second.width)
        rows.append({**base, "variant": "global_then_local", "success": ok, "reason": reason,
                     "shift_mm": round(1000 * float(np.linalg.norm(second.T_adjusted[:3, 3] - T_fixed[:3, 3])), 1)})
    return rows


RING_POSES = ("lying", "standing", "pile")
RING_PILE = 5  # rings in a random-bin scene


def annulus_rows(pose: str, index: int, camera_px: tuple[int, int]) -> list[dict]:
    """Seed 003's tape rolls (``sim.annulus``): each planner's top-1 on one ring scene, as planned
    and after a local adjustment on the hand camera; a marked candidate is not executed."""
    import tempfile

    from core.planners import get_planner
    from sim.annulus import AnnulusSceneConfig, generate_annulus_scene
    from sim.bullet import stdout_to_stderr
    from sim.hand_camera import HandCameraConfig, adjust_near_field
    from sim.world import build_world

    rows = []
    camera = HandCameraConfig(width=camera_px[0], height=camera_px[1])
    with stdout_to_stderr(), tempfile.TemporaryDirectory() as folder:
        config = AnnulusSceneConfig(pose=pose, count=RING_PILE if pose == "pile" else 1)
        scene = generate_annulus_scene(folder, config, seed=SCENE_SEED, index=index)
        with build_world(scene, scene_dir=folder) as world:
            for planner_name in PLANNERS:
                grasps = get_planner(planner_name).plan(scene, seed=0)
                i = top_index(grasps)
                base = {"kind": f"ring_{pose}", "index": index, "scene": scene.name, "planner": planner_name}
                if i is None or not_executable(grasps, i):
                    reason = "no_candidates" if i is None else not_executable(grasps, i)
                    rows += [{**base, "variant": v, "success": False, "reason": reason} for v in ("none", "near_local")]
                    continue
                T, width = grasps.T_world_grasp[i], float(grasps.width[i])
                ok, reason = execute(world, T, width)
                rows.append({**base, "variant": "none", "success": ok, "reason": reason})
                result, _ = adjust_near_field(world, T, width, "local", camera=camera, seed=index)
                ok, reason = execute(world, result.T_adjusted, result.width)
                rows.append({**base, "variant": "near_local", "success": ok, "reason": reason})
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
        low, high = wilson(successes, len(members))
        table.append({**dict(zip(keys, key)), "attempts": len(members), "successes": successes,
                      "success_rate": round(successes / len(members), 4), "ci95": [round(low, 4), round(high, 4)],
                      "reasons": dict(sorted(reasons.items()))})
    return table


ROW_KEYS = {"adjust": ("kind", "index", "planner", "noise", "variant", "mode"), "captures": ("kind", "index", "planner", "variant")}


def merge_attempts(paths: list[Path], study: str) -> list[dict]:
    """The rows of several attempts CSVs of one study; a later file's row replaces an earlier
    one with the same scene, planner and variant (a re-run), keeping the first one's place."""
    merged: dict[tuple, dict] = {}
    for path in paths:
        with path.open() as handle:
            for row in csv.DictReader(handle):
                row.setdefault("mode", "floating")
                row["index"] = int(row["index"])
                row["success"] = row["success"] == "True"
                merged[tuple(row.get(k, "") for k in ROW_KEYS[study])] = row
    return list(merged.values())


def write_attempts(path: Path, rows: list[dict]) -> None:
    """The attempt rows as a CSV file (its folder made), the first row's keys as the header."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def markdown_cell(successes: int, attempts: int) -> str:
    """``p % (s/n) [lo–hi]``: the rate, the counts and the 95 % Wilson interval."""
    low, high = wilson(successes, attempts)
    return f"{100 * successes / max(attempts, 1):.0f} % ({successes}/{attempts}) [{100 * low:.0f}–{100 * high:.0f}]"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", choices=("adjust", "captures", "pose", "spread", "teabox", "annulus", "merge"))
    parser.add_argument("--inputs", default="", help="merge: attempts CSVs, comma-separated (later rows replace earlier)")
    parser.add_argument("--of", default="adjust", choices=("adjust", "captures"), help="merge: which study's CSVs")
    parser.add_argument("--scenes", type=int, default=20, help="scenes per kind")
    parser.add_argument("--first", type=int, default=0, help="index of the first scene of each kind (to extend a study)")
    parser.add_argument("--mode", choices=("floating", "arm"), default="floating", help="the floating hand or the Panda arm")
    parser.add_argument("--planners", default=",".join(PLANNERS), help="adjust: planners to run")
    parser.add_argument("--variants", default=",".join(ADJUST_VARIANTS), help="adjust: variants to run")
    parser.add_argument("--noises", default="none,noisy", help="adjust: none, noisy or both")
    parser.add_argument("--tag", default="", help="suffix of the output files (<study><tag>_attempts.csv)")
    parser.add_argument("--kinds", default=",".join(KINDS))
    parser.add_argument("--pose-noise", default="0.005,5", help="RMS metres,degrees of the execution noise")
    parser.add_argument("--captures", type=int, default=10)
    parser.add_argument("--noise", default="seed003", help="captures/spread: seed003 (±5 mm) or shipped")
    parser.add_argument("--fusions", default=",".join(FUSIONS), help="captures: the fusions to run beside K = 1")
    parser.add_argument("--repeats", type=int, default=8, help="spread: independent sets of captures per K")
    parser.add_argument("--camera", default="320x240", help="hand camera WxH (the seed's is 640x480)")
    parser.add_argument("--out", type=Path, default=Path("docs/eval/issue15"))
    args = parser.parse_args()
    kinds = tuple(args.kinds.split(","))
    MODE["robot"] = args.mode
    planners = tuple(args.planners.split(","))
    variants = tuple(args.variants.split(","))
    noises = tuple({"none": False, "noisy": True}[n] for n in args.noises.split(","))
    if unknown := [v for v in variants if v not in ADJUST_VARIANTS]:
        raise SystemExit(f"--variants: unknown {unknown}; expected some of {ADJUST_VARIANTS}")
    position, angle = (float(v) for v in args.pose_noise.split(","))
    camera = tuple(int(v) for v in args.camera.split("x"))
    rows: list[dict] = []
    started = time.perf_counter()
    if args.study == "merge":
        rows = merge_attempts([Path(p) for p in args.inputs.split(",")], args.of)
        write_attempts(args.out / f"{args.of}{args.tag}_attempts.csv", rows)
        keys = ("mode", "kind", "planner", "noise", "variant") if args.of == "adjust" else ("kind", "planner", "variant")
        summary = {"study": args.of, "merged_from": args.inputs.split(","), "seed": SCENE_SEED,
                   "cells": summarize(rows, keys), "overall": summarize(rows, tuple(k for k in keys if k != "kind"))}
        (args.out / f"{args.of}{args.tag}_summary.json").write_text(json.dumps(summary, indent=1))
        for cell in summary["cells"] + summary["overall"]:
            label = " | ".join(str(cell.get(k, "all")) for k in keys)
            print(f"| {label} | {markdown_cell(cell['successes'], cell['attempts'])} | {cell['reasons']} |")
        return 0
    if args.study == "spread":
        for kind in kinds:
            rows += spread_rows(kind, args.repeats, args.noise)
        args.out.mkdir(parents=True, exist_ok=True)
        summary = {"study": "spread", "noise": args.noise, "repeats": args.repeats, "seed": SCENE_SEED, "rows": rows}
        (args.out / f"spread_{args.noise}.json").write_text(json.dumps(summary, indent=1))
        print(json.dumps(rows, indent=1))
        return 0
    if args.study == "annulus":
        for pose in (kinds if set(kinds) <= set(RING_POSES) else RING_POSES):
            for index in range(args.first, args.first + args.scenes):
                rows += annulus_rows(pose, index, camera)  # type: ignore[arg-type]
                print(f"ring {pose} {index + 1 - args.first}/{args.scenes} ({time.perf_counter() - started:.0f} s)", file=sys.stderr)
        write_attempts(args.out / f"annulus{args.tag}_attempts.csv", rows)
        summary = {"study": "annulus", "scenes_per_pose": args.scenes, "seed": SCENE_SEED, "rings_per_pile": RING_PILE,
                   "hand_camera_px": list(camera), "cells": summarize(rows, ("kind", "planner", "variant"))}
        (args.out / f"annulus{args.tag}_summary.json").write_text(json.dumps(summary, indent=1))
        print(json.dumps(summary["cells"], indent=1))
        return 0
    if args.study == "teabox":
        for trial in range(args.scenes):
            rows += teabox_rows(trial, camera)  # type: ignore[arg-type]
            print(f"teabox {trial + 1}/{args.scenes} ({time.perf_counter() - started:.0f} s)", file=sys.stderr)
        write_attempts(args.out / "teabox_attempts.csv", rows)
        summary = {"study": "teabox", "trials": args.scenes, "seed": SCENE_SEED, "urdf": TEABOX_URDF,
                   "hand_camera_px": list(camera), "cells": summarize(rows, ("variant",))}
        (args.out / "teabox_summary.json").write_text(json.dumps(summary, indent=1))
        print(json.dumps(summary["cells"], indent=1))
        return 0
    if args.study == "pose":
        for kind in kinds:
            for index in range(args.scenes):
                rows += pose_rows(kind, index, args.captures, args.noise)
        write_attempts(args.out / f"pose_{args.noise}_attempts.csv", rows)
        summary = {"study": "pose", "noise": args.noise, "captures": args.captures, "scenes_per_kind": args.scenes,
                   "seed": SCENE_SEED, "angle_deg": POSE_ANGLE_DEG, "centre_mm": POSE_CENTRE_MM, "rows": pose_summary(rows)}
        (args.out / f"pose_{args.noise}_summary.json").write_text(json.dumps(summary, indent=1))
        print(json.dumps(summary["rows"], indent=1))
        return 0
    for kind in kinds:
        for index in range(args.first, args.first + args.scenes):
            if args.study == "adjust":
                rows += adjust_rows(kind, index, (position, angle), camera, planners, variants, noises)  # type: ignore[arg-type]
            else:
                rows += capture_rows(kind, index, args.captures, args.noise, tuple(args.fusions.split(",")))
            print(f"{kind} {index + 1 - args.first}/{args.scenes} ({time.perf_counter() - started:.0f} s)", file=sys.stderr)
    write_attempts(args.out / f"{args.study}{args.tag}_attempts.csv", rows)
    keys = ("kind", "planner", "noise", "variant") if args.study == "adjust" else ("kind", "planner", "variant")
    summary = {"study": args.study, "scenes_per_kind": args.scenes, "first_scene": args.first, "kinds": kinds,
               "seed": SCENE_SEED, "mode": args.mode, "pose_noise_rms_m_deg": [position, angle] if args.study == "adjust" else None,
               "hand_camera_px": list(camera) if args.study == "adjust" else None,
               "captures": args.captures if args.study == "captures" else None,
               "capture_noise": args.noise if args.study == "captures" else None,
               "cells": summarize(rows, keys), "overall": summarize(rows, keys[1:])}
    (args.out / f"{args.study}{args.tag}_summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary["overall"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
