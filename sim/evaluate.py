"""Clutter-removal evaluation (VGN's protocol, Breyer et al. 2020, §V-A).

Each round generates a scene of a given kind from ``(seed, round)`` (VGN: 5 objects
per packed or pile round, ``EvalConfig.objects_per_round``), then loops:

1. plan on the current RGB-D capture and rank the candidates (a marked candidate,
   prefilter code != OK, never ranks above an unmarked one);
2. execute the top-1 grasp, optionally off its pose by seeded execution noise
   (``pose_noise``: RMS metres and degrees, drawn per attempt), optionally adjusted
   just before it runs (``adjust``, seed 004: on the hand camera's near-field view, which
   sees the noise, or on the scene's cloud, which does not; ``sim.hand_camera``);
3. remove the object that was lifted (on ``success`` or ``wrong_object``), let the
   rest settle, and render the scene again.

A round stops when the table is clear, after ``max_consecutive_failures`` (2)
failures in a row, or after ``max_attempts``. Objects knocked off the table are
removed too, but do not count as removed by a grasp.

The two figures VGN reports, per scene kind:

- grasp success rate = successes / attempts (an attempt is an executed grasp);
- declutter rate = objects removed by a grasp / objects placed, over all rounds.
  A ``wrong_object`` grasp removes an object (VGN counts any lifted object) but is
  not a success here.

Rounds are independent and seeded, so the numbers are the same whichever backend
(in-process, local process pool, Ray) runs them and in whatever order. Each failed
attempt's scene goes to a failure gallery (:mod:`sim.gallery`).
"""

from __future__ import annotations

import csv
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.grasps import GraspSet, Prefilter
from sim.backends import Backend

RANKERS = ("heuristic", "random", "default")
KINDS = ("single", "packed", "pile")
CSV_FIELDS = (
    "round", "attempt", "scene", "key", "success", "reason", "sentence", "objects_left", "noise_mm", "noise_deg",
    "plan_s", "sim_s", "adjust_status", "adjust_mm",
)
NOT_ATTEMPTS = ("no_candidates", "not_graspable", "no_attempt")  # rows that record why a round ran no grasp
REMOVING = ("success", "wrong_object")  # reasons whose grasp took an object off the table
FELL_OFF_MARGIN = 0.05  # m below the table top: the object left the table
DEFAULT_PLANNER = "edge_pairs"
VGN_OBJECTS_PER_ROUND = 5  # VGN's clutter-removal rounds place 5 objects (packed and pile)
GALLERY_LIMIT = 50  # failures kept in the gallery per run
ADJUST_SEARCHES = ("none", "local", "global")  # seed 004's searches (sim.hand_camera)
ADJUST_VIEWS = ("near", "head")
HANDS = ("two_finger", "three_finger")  # EvalConfig.hand: a hand every grasp runs on, whatever its kind


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run.

    Attributes:
        kind: scene kind, ``single`` | ``packed`` | ``pile``.
        rounds: scenes generated.
        seed: base seed (round r uses scene index r).
        ranker: ``heuristic`` (the planner's score), ``random``, ``default`` (the
            shipped model) or a path to a saved model JSON.
        mode: ``arm`` or ``floating``.
        planner: registry name of the planner (``core.planners.get_planner``); each
            grasp runs on its kind's hand (floating or on the arm).
        hand: None, or run every grasp on this hand instead (``two_finger`` or
            ``three_finger``: e.g. the CNN's or the edge pairs' top-down grasps on the
            three-finger hand, at the same pose and width).
        objects_per_round: objects placed in a packed or pile round (VGN: 5); a
            single round has one. Overrides the generator's ranges (3-6, 4-8), which
            the shipped scenes keep.
        pose_noise: (position RMS m, angle RMS degrees) of the execution noise on each
            attempt's grasp pose, or None for none.
        adjust: ``none``, or adjust each executed grasp first by the ``local`` or ``global``
            search of seed 004.
        adjust_view: the adjustment's view: ``near`` (the hand camera at the pregrasp)
            or ``head`` (the scene's cloud).
        max_attempts: grasp attempts per round at most.
        max_consecutive_failures: a round stops after this many failures in a row (VGN: 2).
        settle_steps: steps the remaining objects settle after a removal (1 s).
        gallery_limit: failed attempts kept in the failure gallery (the first ones).
        workers: local worker processes (1 runs in this process).
        ray_address: run rounds on a Ray cluster (address, ``auto`` or ``local``) instead.
    """

    kind: str = "pile"
    rounds: int = 10
    seed: int = 0
    ranker: str = "heuristic"
    mode: str = "arm"
    planner: str = DEFAULT_PLANNER
    hand: str | None = None
    objects_per_round: int = VGN_OBJECTS_PER_ROUND
    pose_noise: tuple[float, float] | None = None
    adjust: str = "none"
    adjust_view: str = "near"
    max_attempts: int = 16
    max_consecutive_failures: int = 2
    settle_steps: int = 240
    gallery_limit: int = GALLERY_LIMIT
    workers: int = 1
    ray_address: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"EvalConfig.kind: expected one of {KINDS}, got {self.kind!r}")
        if self.mode not in ("arm", "floating"):
            raise ValueError(f"EvalConfig.mode: expected 'arm' or 'floating', got {self.mode!r}")
        for name in ("rounds", "max_attempts", "max_consecutive_failures", "workers", "objects_per_round"):
            if getattr(self, name) < 1:
                raise ValueError(f"EvalConfig.{name}: expected at least 1, got {getattr(self, name)}")
        for name in ("settle_steps", "gallery_limit"):
            if getattr(self, name) < 0:
                raise ValueError(f"EvalConfig.{name}: expected >= 0, got {getattr(self, name)}")
        if self.ranker not in RANKERS and not Path(self.ranker).is_file():
            raise ValueError(
                f"EvalConfig.ranker: expected one of {RANKERS} or a model file, got {self.ranker!r}"
            )
        _check_planner(self.planner)
        if self.hand is not None and self.hand not in HANDS:
            raise ValueError(f"EvalConfig.hand: expected None or one of {HANDS}, got {self.hand!r}")
        if self.adjust not in ADJUST_SEARCHES:
            raise ValueError(f"EvalConfig.adjust: expected one of {ADJUST_SEARCHES}, got {self.adjust!r}")
        if self.adjust_view not in ADJUST_VIEWS:
            raise ValueError(f"EvalConfig.adjust_view: expected one of {ADJUST_VIEWS}, got {self.adjust_view!r}")
        if self.pose_noise is not None:
            from sim.perturb import check_pose_noise

            try:
                position, angle = self.pose_noise
                noise = check_pose_noise(position, angle)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"EvalConfig.pose_noise: expected (metres, degrees) RMS: {exc}") from None
            object.__setattr__(self, "pose_noise", noise)

    @property
    def label(self) -> str:
        """Short name of the ranker for tables and charts."""
        return self.ranker if self.ranker in RANKERS else Path(self.ranker).stem

    @property
    def stem(self) -> str:
        """The run's file name stem: ``<kind>_<ranker>_<mode>``, then planner, hand, noise and adjustment if set."""
        parts = [self.kind, self.label, self.mode]
        if self.planner != DEFAULT_PLANNER:
            parts.append(self.planner)
        if self.hand is not None:
            parts.append(self.hand)
        if self.pose_noise is not None:
            parts.append(f"noise{1000 * self.pose_noise[0]:g}mm{self.pose_noise[1]:g}deg")
        if self.adjust != "none":
            parts.append(f"adjust_{self.adjust}_{self.adjust_view}")
        return "_".join(parts)


def _check_planner(name: str) -> None:
    """ValueError unless ``name`` is a registered planner (every kind's hand runs in both modes:
    the suction cup and the three-finger hand are mounted on the arm by ``sim.hands.MountedTool``)."""
    from core.planners import planner_entries

    entries = {entry.name: entry for entry in planner_entries()}
    if name not in entries:
        raise ValueError(f"EvalConfig.planner: unknown planner {name!r}; expected one of {sorted(entries)}")


def _model_path(ranker: str) -> Path | None:
    """The model file of a ranker name; ``default`` is what ``models/default.json`` ships
    (None when that is the heuristic)."""
    from core.ranking.default import default_ranker

    if ranker == "default":
        return default_ranker().model_path
    if ranker in RANKERS:
        return None
    return Path(ranker)


def rank_order(
    grasps: Any, ranker: str, rng: np.random.Generator, model: Any | None = None
) -> npt.NDArray[np.intp]:
    """(N,) candidate indices, best first: prefilter-OK candidates before the others.

    Args:
        grasps: the GraspSet.
        ranker: ``random`` (a seeded permutation), or any other ranker name: the
            ``model``'s scores when given, else the planner's ``scores``.
        rng: the round's random stream (``random`` only).
        model: a fitted ranker (``decision_function`` over ``grasps.features``), or None.
    """
    from core.grasps import rank_order as order_by_score

    n = len(grasps)
    if ranker == "random":
        scores = rng.permutation(n).astype(np.float64)
    elif model is None:
        scores = np.asarray(grasps.scores, dtype=np.float64)
    else:
        from core.ranking import score_grasps

        scores = score_grasps(model, grasps)  # the model's columns by name (issue 11)
    return order_by_score(scores, grasps.prefilter, grasps.keys)  # prefilter OK first, NaN last


def scene_config(config: EvalConfig) -> Any:
    """The SceneGenConfig of the run's scenes: the generator's, with ``objects_per_round`` objects."""
    from sim.scenegen import SceneGenConfig

    count = (config.objects_per_round, config.objects_per_round)
    return SceneGenConfig(kind=config.kind, packed_count=count, pile_count=count)


def execution_error(config: EvalConfig, round_index: int, attempt: int) -> npt.NDArray[np.float64]:
    """(4, 4) attempt ``attempt`` of round ``round_index``'s seeded execution noise, in the
    grasp frame (the identity when ``config.pose_noise`` is None)."""
    if config.pose_noise is None:
        return np.eye(4)
    from sim.perturb import PerturbationConfig, attempt_seed, sample_perturbation

    noise = PerturbationConfig.pose_only(*config.pose_noise)
    rng = np.random.default_rng(attempt_seed(config.seed, round_index, attempt))
    return sample_perturbation(rng, noise).T_grasp_perturbed


def executed_pose(
    config: EvalConfig, round_index: int, attempt: int, T_world_grasp: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """(4, 4) the pose attempt ``attempt`` of round ``round_index`` executes: the grasp,
    moved by that attempt's seeded execution noise when ``config.pose_noise`` is set."""
    return np.asarray(T_world_grasp, dtype=np.float64) @ execution_error(config, round_index, attempt)


def _offset(T_a: npt.NDArray[np.float64], T_b: npt.NDArray[np.float64]) -> tuple[float, float]:
    """(mm, degrees) between two poses."""
    from sim.robot import pose_error

    metres, radians = pose_error(T_a, T_b)
    return 1000.0 * metres, float(np.degrees(radians))


@dataclass
class RoundResult:
    """One round: its CSV-ready rows, and the scenes of its failed attempts.

    Attributes:
        rows: one dict per attempt (``CSV_FIELDS`` and ``objects_total``).
        failed_scenes: attempt -> the Scene that attempt planned on (at most
            ``gallery_limit`` of them).
    """

    rows: list[dict[str, Any]]
    failed_scenes: dict[int, Any] = field(default_factory=dict)


def _rerender(scene: Any, poses: dict[int, npt.NDArray[np.float64]], config: EvalConfig, rng: np.random.Generator) -> Any:
    """The scene with only the objects in ``poses`` (id -> T_world_obj), settled and re-rendered."""
    from core.scene import Scene, SceneObject
    from core.sensor_noise import apply_sensor_noise
    from sim.bullet import connect_direct
    from sim.objects import base_link_pose, load_object
    from sim.scenegen import add_table, render

    gen = scene_config(config)
    kept = [obj for obj in scene.objects if obj.id in poses]
    client = connect_direct()
    try:
        client.setGravity(0.0, 0.0, -9.81)
        client.setTimeStep(gen.dt)
        add_table(client, gen)
        bodies = [load_object(client, obj.urdf, obj.scale, poses[obj.id]) for obj in kept]
        for _ in range(config.settle_steps):
            client.stepSimulation()
        rgb, depth, body_map = render(client, scene.K, scene.T_world_cam, gen.camera, gen.shadows)
        segmentation = np.zeros(body_map.shape, dtype=np.int32)
        objects = []
        for obj, body in zip(kept, bodies):
            T = base_link_pose(client, body)
            if T[2, 3] < scene.table_z - FELL_OFF_MARGIN:
                continue
            segmentation[body_map == body] = obj.id
            objects.append(SceneObject(obj.id, obj.urdf, obj.scale, T))
    finally:
        client.disconnect()
    if gen.noise is not None:
        depth = apply_sensor_noise(depth, scene.K[0, 0], gen.noise, rng)
    return Scene(
        name=scene.name, rgb=rgb, depth=depth, K=scene.K, T_world_cam=scene.T_world_cam,
        table_z=scene.table_z, T_world_robot=scene.T_world_robot, segmentation=segmentation,
        objects=tuple(objects),
    )


def _load_ranker(config: EvalConfig, feature_names: tuple[str, ...]) -> Any | None:
    """The fitted model of ``config.ranker``, or None (heuristic, random)."""
    model_path = _model_path(config.ranker)
    if model_path is None:
        return None
    from core.ranking import load_model

    return load_model(model_path, feature_names=feature_names)


def marked_reason(grasps: GraspSet, index: int) -> str:
    """Why a ``NOT_GRASPABLE`` candidate is not executed (the centre-point planner's status), or its code."""
    if "status" in grasps.feature_names and grasps.planner == "centre_point":
        from core.planners.centre_point import STATUS_MEANINGS, status_of

        status = status_of(grasps)[index]
        return f"{status} ({STATUS_MEANINGS[status]})"
    return Prefilter(int(grasps.prefilter[index])).name.lower()


def run_round(config: EvalConfig, round_index: int) -> RoundResult:
    """All attempts of one round, as CSV-ready rows, with the scenes of its failed attempts."""
    from core.planners import get_planner
    from core.planners.gpa import candidate_kinds
    from sim.bullet import stdout_to_stderr
    from sim.execute_kinds import execute_candidate
    from sim.scenegen import generate_scene
    from sim.world import build_world

    planner = get_planner(config.planner)
    with stdout_to_stderr():
        scene = generate_scene(scene_config(config), seed=config.seed, index=round_index)
        n_objects = len(scene.objects)
        rng = np.random.default_rng([config.seed, round_index])
        result = RoundResult(rows=[])
        rows = result.rows
        model: Any | None = None
        failures = 0
        for attempt in range(config.max_attempts):
            if not scene.objects or failures >= config.max_consecutive_failures:
                break
            started = time.perf_counter()
            grasps = planner.plan(scene, seed=config.seed)
            if model is None and len(grasps):
                model = _load_ranker(config, grasps.feature_names)
            order = rank_order(grasps, config.ranker, rng, model)
            plan_s = time.perf_counter() - started
            row = {"round": round_index, "attempt": attempt, "scene": scene.name, "objects_left": len(scene.objects)}
            if len(order) == 0:
                rows.append({**row, "key": "", "success": False, "reason": "no_candidates",
                             "sentence": "The planner found no candidates", "noise_mm": 0.0, "noise_deg": 0.0,
                             "plan_s": plan_s, "sim_s": 0.0})
                break
            best = int(order[0])
            if grasps.prefilter[best] == Prefilter.NOT_GRASPABLE:  # seed 003: marked with its reason, never executed
                rows.append({**row, "key": str(grasps.keys[best]), "success": False, "reason": "not_graspable",
                             "sentence": f"The best candidate is marked: {marked_reason(grasps, best)}",
                             "noise_mm": 0.0, "noise_deg": 0.0, "plan_s": plan_s, "sim_s": 0.0})
                break
            T_world_grasp = executed_pose(config, round_index, attempt, grasps.T_world_grasp[best])
            noise_mm, noise_deg = _offset(grasps.T_world_grasp[best], T_world_grasp)
            width = float(grasps.width[best])
            adjusted: dict[str, Any] = {"adjust_status": "", "adjust_mm": ""}
            started = time.perf_counter()
            with build_world(scene) as world:
                if config.adjust != "none":
                    from sim.hand_camera import adjusted_attempt

                    T_world_grasp, width, summary = adjusted_attempt(
                        world, grasps.T_world_grasp[best], width, execution_error(config, round_index, attempt),
                        config.adjust, config.adjust_view, config.mode, seed=attempt,
                    )
                    adjusted = {"adjust_status": summary["status"], "adjust_mm": summary["shift_mm"]}
                kind = config.hand or str(candidate_kinds(grasps)[best])  # GPA sets mix suction, three and two fingers
                outcome = execute_candidate(world, kind, T_world_grasp, width, mode=config.mode, seed=config.seed)
                ids = [obj.id for obj in world.objects]
                poses = dict(zip(ids, world.object_poses()))
            sim_s = time.perf_counter() - started
            rows.append(
                {**row, "key": str(grasps.keys[best]), "success": outcome.success, "reason": outcome.reason,
                 "sentence": outcome.sentence(), "noise_mm": round(noise_mm, 6), "noise_deg": round(noise_deg, 6),
                 "plan_s": plan_s, "sim_s": sim_s, **adjusted}
            )
            if not outcome.success and len(result.failed_scenes) < config.gallery_limit:
                result.failed_scenes[attempt] = scene
            failures = 0 if outcome.success else failures + 1
            if outcome.lifted_object is not None:
                poses.pop(outcome.lifted_object, None)
            if outcome.reason != "unreachable":  # nothing moved when the arm never started
                scene = _rerender(scene, poses, config, rng)
        for r in rows:
            r["objects_total"] = n_objects
        if not rows:
            rows.append({"round": round_index, "attempt": -1, "scene": scene.name, "key": "", "success": False,
                         "reason": "no_attempt", "sentence": "The round ran no grasp", "objects_left": len(scene.objects),
                         "noise_mm": 0.0, "noise_deg": 0.0, "plan_s": 0.0, "sim_s": 0.0, "objects_total": n_objects})
    return result


def summarize(rows: list[dict[str, Any]], config: EvalConfig) -> dict[str, Any]:
    """VGN's two figures over all rounds, and the counts by reason.

    ``success_rate`` = successes / attempts; ``declutter_rate`` = objects removed by a
    grasp (``success`` or ``wrong_object``) / objects placed; both fractions in [0, 1].
    """
    attempts = [r for r in rows if r["reason"] not in NOT_ATTEMPTS]
    successes = sum(bool(r["success"]) for r in attempts)
    placed = sum({r["round"]: int(r["objects_total"]) for r in rows}.values())
    removed = sum(1 for r in attempts if r["reason"] in REMOVING)
    reasons: dict[str, int] = {}
    for r in rows:
        reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    return {
        "config": asdict(config) | {"ranker_label": config.label},
        "rounds": len({r["round"] for r in rows}),
        "attempts": len(attempts),
        "successes": successes,
        "success_rate": round(successes / len(attempts), 6) if attempts else 0.0,
        "objects_placed": placed,
        "objects_removed": removed,
        "declutter_rate": round(removed / placed, 6) if placed else 0.0,
        "reasons": dict(sorted(reasons.items())),
    }


def evaluate(config: EvalConfig, out: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Run every round (in a process pool when ``workers > 1``); write CSV, JSON, PNG and the gallery to ``out``.

    Returns:
        The summary (see :func:`summarize`), with ``gallery``: failures seen, shown, limit.
    """
    from sim.gallery import Gallery

    _model_path(config.ranker)  # a missing default model fails before any work
    gallery = None
    if out is not None:
        gallery = Gallery(Path(out) / "gallery", config.stem, config.gallery_limit, config.mode, config.seed,
                          config.pose_noise)
    rows: list[dict[str, Any]] = []
    failures = 0
    with Backend(config.workers, config.ray_address) as backend:
        handles = [backend.submit(run_round, config, r) for r in range(config.rounds)]
        for handle in handles:  # in round order; each round's scenes are written, then dropped
            result = backend.result(handle)
            rows.extend(result.rows)
            failed = [r for r in result.rows if failed_attempt(r)]
            failures += len(failed)
            if gallery is not None:
                gallery.add(failed, result.failed_scenes)
    summary = summarize(rows, config)
    summary["config"].pop("ray_address")  # the backend does not change the numbers
    summary["gallery"] = {"failures": failures, "shown": min(failures, config.gallery_limit),
                          "limit": config.gallery_limit}
    if out is not None:
        assert gallery is not None
        write_outputs(Path(out), config.stem, rows, summary)
        gallery.write()
    return summary


def failed_attempt(row: dict[str, Any]) -> bool:
    """True for an executed grasp that did not succeed."""
    return row["reason"] not in NOT_ATTEMPTS and not row["success"]


def write_outputs(out: Path, stem: str, rows: list[dict[str, Any]], summary: dict[str, Any]) -> None:
    """attempts_<stem>.csv, summary_<stem>.json, and chart.png over every summary in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    with (out / f"attempts_{stem}.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=[*CSV_FIELDS, "objects_total"])
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "plan_s": f"{row['plan_s']:.4f}", "sim_s": f"{row['sim_s']:.4f}"})
    (out / f"summary_{stem}.json").write_text(json.dumps(summary, indent=2, sort_keys=True))
    summaries = [json.loads(p.read_text()) for p in sorted(out.glob("summary_*.json"))]
    draw_chart(summaries, out / "chart.png")


def declutter_percent(summary: dict[str, Any]) -> float:
    """The declutter rate of a summary in percent (also of summaries written before it had one)."""
    if "declutter_rate" in summary:
        return 100.0 * float(summary["declutter_rate"])
    return float(summary["percent_cleared"])  # summaries written before declutter_rate


def draw_chart(summaries: list[dict[str, Any]], path: Path) -> Path:
    """A bar chart (PNG) of success rate and declutter rate per run."""
    import cv2

    bar, gap, height, top, left = 28, 24, 300, 40, 50
    width = left + len(summaries) * (2 * bar + gap) + gap
    image = np.full((height + top + 90, max(width, 360), 3), 255, np.uint8)
    cv2.putText(image, "success rate (blue) / declutter rate (orange)", (10, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    base = top + height
    cv2.line(image, (left - 5, base), (image.shape[1] - 5, base), (0, 0, 0), 1)
    for tick in (0, 25, 50, 75, 100):
        y = base - int(height * tick / 100)
        cv2.putText(image, str(tick), (8, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1)
    for i, s in enumerate(summaries):
        x = left + gap + i * (2 * bar + gap)
        for j, (value, colour) in enumerate(((100 * s["success_rate"], (200, 110, 30)), (declutter_percent(s), (40, 140, 240)))):
            y = base - int(height * value / 100)
            cv2.rectangle(image, (x + j * bar, y), (x + (j + 1) * bar - 4, base), colour, -1)
        label = f"{s['config']['kind']}/{s['config']['ranker_label']}"
        cv2.putText(image, label[:14], (x - 4, base + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1)
        cv2.putText(image, s["config"]["mode"], (x, base + 34), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (90, 90, 90), 1)
        if s["config"].get("pose_noise"):
            metres, degrees = s["config"]["pose_noise"]
            noise = f"{1000 * metres:g}mm/{degrees:g}deg"
            cv2.putText(image, noise, (x - 4, base + 50), cv2.FONT_HERSHEY_SIMPLEX, 0.3, (90, 90, 90), 1)
    cv2.imwrite(str(path), image)
    return path
