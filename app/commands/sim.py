"""`grasplab sim` and `grasplab simlabel`: run grasps in pybullet from the shell.

The outcome JSON goes to stdout; pybullet's own prints (C code writing to file
descriptor 1) are sent to stderr for the whole run, so stdout stays clean.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Literal

from tyro.conf import Positional

from core.errors import GraspLabError


def _load(scene_arg: str):  # -> tuple[Scene, Path | None]
    from core.scene_io import load_any, resolve_scene

    path = resolve_scene(scene_arg)
    return load_any(scene_arg), (path if path.is_dir() else None)


def _grasps_for_key(scene, key: str):  # -> list[PlannedGrasp]
    from sim.plan_json import PlannedGrasp

    try:
        from core.planners.edge_pairs import features_for_keys
    except ImportError as exc:  # pragma: no cover - the planner ships with the project
        raise GraspLabError(f"--key needs the edge_pairs planner, which is not available ({exc}); use --plan") from exc
    grasps = features_for_keys(scene, [key])
    return [PlannedGrasp(0, key, grasps.T_world_grasp[0], float(grasps.width[0]), None)]


def _trace_path(trace: Path, rank: int, key: str, many: bool) -> Path:
    if not many:
        return trace
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", key)
    return trace.with_name(f"{trace.stem}_{rank:03d}_{safe}{trace.suffix or '.npz'}")


def sim(
    scene: Positional[str],
    key: str | None = None,
    plan: Path | None = None,
    top: int = 5,
    mode: Literal["arm", "floating"] = "arm",
    trace: Path | None = None,
    seed: int = 0,
    world: Literal["auto", "objects", "cloud"] = "auto",
    adjust: Literal["none", "local", "global"] = "none",
    adjust_view: Literal["near", "head"] = "near",
) -> int:
    """Run grasps on a scene in pybullet and print the outcomes as JSON.

    Args:
        scene: a scene folder, a native .npz, or the name of a shipped scene.
        key: the candidate key to run (recomputed by the edge_pairs planner).
        plan: a plan JSON file (FORMATS.md, from `grasplab plan --format json`) to run.
        top: with --plan, run the first TOP grasps of the file.
        mode: "arm" (the full Panda at T_world_robot) or "floating" (the hand alone).
        trace: write the SimTrace npz here (with --plan: one file per grasp, suffixed).
        seed: seed of the trial (same seed, same outcome).
        world: build the world from the scene's objects, from its point cloud, or auto.
        adjust: adjust each grasp first (seed 004): local (the pose and two 45° turns) or global (a grid).
        adjust_view: adjust on the near-field view of a camera on the hand at the pregrasp, or on the scene's cloud.
    """
    from sim.bullet import stdout_to_stderr

    if (key is None) == (plan is None):
        raise GraspLabError("sim: give exactly one of --key KEY or --plan FILE")
    if top < 1:
        raise GraspLabError(f"sim: --top: expected at least 1, got {top}")
    with stdout_to_stderr():
        result = _run_sim(scene, key, plan, top, mode, trace, seed, world, (adjust, adjust_view))
    print(json.dumps(result, indent=2))
    return 0


def _run_sim(
    scene_arg: str, key: str | None, plan: Path | None, top: int, mode: str, trace: Path | None, seed: int, source: str,
    adjust: tuple[str, str] = ("none", "near"),
) -> dict[str, object]:
    from sim.execute import execute_grasp
    from sim.plan_json import read_plan
    from sim.world import build_world

    scene, scene_dir = _load(scene_arg)
    if plan is not None:
        plan_scene, grasps = read_plan(plan)
        if plan_scene is not None and plan_scene != scene.name:
            print(f"warning: {plan.name}: scene {plan_scene!r} differs from {scene.name!r}", file=sys.stderr)
        grasps = grasps[:top]
    else:
        assert key is not None
        grasps = _grasps_for_key(scene, key)
    results = []
    with build_world(scene, scene_dir=scene_dir, source=source) as world_:
        for grasp in grasps:
            T_world_grasp, width, adjusted = grasp.T_world_grasp, grasp.width, None
            if adjust[0] != "none":
                from sim.hand_camera import adjust_before_run

                T_world_grasp, width, adjusted = adjust_before_run(world_, T_world_grasp, width, adjust[0], adjust[1], mode, seed)
            outcome = execute_grasp(world_, T_world_grasp, width, mode=mode, seed=seed, record=trace is not None)
            entry: dict[str, object] = {"rank": grasp.rank, "key": grasp.key, **outcome.to_dict()}
            if adjusted is not None:
                entry["adjustment"] = adjusted
            if trace is not None and outcome.trace is not None:
                path = _trace_path(trace, grasp.rank, grasp.key, plan is not None)
                entry["trace"] = str(outcome.trace.save(path))
            results.append(entry)
    if key is not None:
        return {"scene": scene.name, "world": world_.source, **results[0]}
    reasons: dict[str, int] = {}
    for entry in results:
        reasons[str(entry["reason"])] = reasons.get(str(entry["reason"]), 0) + 1
    return {
        "scene": scene.name,
        "mode": mode,
        "world": world_.source,
        "grasps": results,
        "summary": {
            "attempts": len(results),
            "successes": sum(bool(e["success"]) for e in results),
            "reasons": reasons,
        },
    }


def simlabel(
    scenes: Positional[tuple[str, ...]],
    db: Path = Path("labels.sqlite"),
    trials: int = 5,
    workers: int = 1,
    ray: str | None = None,
    seed: int = 0,
    labeler: str = "sim",
    limit: int | None = None,
) -> int:
    """Label each scene's prefiltered candidates by floating-hand trials under perturbations.

    Each candidate (prefilter OK) runs TRIALS seeded trials with pose noise (~5 mm, 5°)
    and friction variation; its success fraction becomes a 0/1/2 `sim` label (rule in
    sim/simlabel.py). Keys that already have a `sim` label are skipped (resume).

    Args:
        scenes: scene folders, native .npz files, or names of shipped scenes.
        db: the label store file (created on first use).
        trials: perturbed trials per candidate.
        workers: local worker processes.
        ray: a Ray cluster address (or auto / local) to run the trials on instead.
        seed: seed of the perturbations.
        labeler: the labeler name written with the labels.
        limit: label at most this many candidates per scene (rank order).
    """
    from sim.bullet import stdout_to_stderr
    from sim.simlabel import SimLabelConfig, simlabel_scenes

    config = SimLabelConfig(trials=trials, workers=workers, ray_address=ray, seed=seed, labeler=labeler, limit=limit)
    with stdout_to_stderr():
        summary = simlabel_scenes(list(scenes), db, config)
    print(json.dumps(summary, indent=2))
    return 0


def eval_(
    kind: Literal["single", "packed", "pile"] = "pile",
    rounds: int = 10,
    seed: int = 0,
    ranker: str = "heuristic",
    mode: Literal["arm", "floating"] = "arm",
    planner: str = "edge_pairs",
    hand: Literal["two_finger", "three_finger"] | None = None,
    objects: int = 5,
    pose_noise: str | None = None,
    adjust: Literal["none", "local", "global"] = "none",
    adjust_view: Literal["near", "head"] = "near",
    workers: int = 1,
    ray: str | None = None,
    max_attempts: int = 16,
    gallery_limit: int = 50,
    out: Path = Path("eval_out"),
) -> int:
    """Clutter-removal evaluation (VGN protocol): generate, plan, grasp top-1, remove, repeat.

    Reports VGN's two figures: grasp success rate (successes / attempts) and declutter
    rate (objects removed / objects placed). Writes attempts_<run>.csv, summary_<run>.json
    and chart.png to OUT, the failure gallery to OUT/gallery/ (README.md, gallery.csv and
    one scene .npz per failed attempt), and prints the summary JSON. <run> is
    <kind>_<ranker>_<mode>, then the planner (if not edge_pairs) and the noise (if any).

    Args:
        kind: scene kind.
        rounds: scenes generated (round r is scene index r of SEED).
        seed: base seed; the same seed gives the same numbers on any backend.
        ranker: heuristic, random, default (the shipped model) or a model JSON path.
        mode: arm or floating.
        planner: the planner, by registry name (each grasp runs on its kind's hand, in either mode).
        hand: run every grasp on this hand instead of its kind's (e.g. --planner cnn --hand three_finger).
        objects: objects per packed or pile round (VGN: 5; single rounds have one).
        pose_noise: execution noise M,DEG, RMS metres and degrees on each executed grasp pose, seeded per attempt (0.003,3 = 3 mm, 3 deg).
        adjust: adjust each executed grasp first (seed 004): local (the pose and two 45° turns) or global (a grid).
        adjust_view: adjust on the near-field view of a camera on the hand (it sees the execution noise) or on the scene's cloud.
        workers: local worker processes.
        ray: a Ray cluster address (or auto / local) to run rounds on instead of local workers.
        max_attempts: grasp attempts per round at most.
        gallery_limit: the failure gallery keeps the first this many failed attempts.
        out: output folder.
    """
    from sim.bullet import stdout_to_stderr
    from sim.evaluate import EvalConfig, evaluate
    from sim.perturb import parse_pose_noise

    noise = None
    if pose_noise is not None:
        try:
            noise = parse_pose_noise(pose_noise)
        except ValueError as exc:
            raise GraspLabError(f"eval: --pose-noise: {exc}") from None
    try:
        config = EvalConfig(
            kind=kind, rounds=rounds, seed=seed, ranker=ranker, mode=mode, planner=planner, hand=hand,
            objects_per_round=objects, pose_noise=noise, adjust=adjust, adjust_view=adjust_view, workers=workers, max_attempts=max_attempts,
            gallery_limit=gallery_limit, ray_address=ray,
        )
    except ValueError as exc:
        raise GraspLabError(f"eval: {_flag_message(str(exc))}") from None
    with stdout_to_stderr():
        summary = evaluate(config, out)
    print(json.dumps(summary, indent=2))
    return 0


_FLAGS = {"objects_per_round": "objects", "ray_address": "ray"}


def _flag_message(message: str) -> str:
    """``EvalConfig.max_attempts: ...`` -> ``--max-attempts: ...`` (the flag the user typed)."""
    match = re.match(r"EvalConfig\.(\w+): (.*)", message)
    if match is None:
        return message
    name = _FLAGS.get(match.group(1), match.group(1))
    return f"--{name.replace('_', '-')}: {match.group(2)}"
