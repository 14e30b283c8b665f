"""Planner commands: `grasplab plan` (edge-pair grasps of a scene) and `grasplab features --list`."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Literal

from core.errors import GraspLabError

GRIPPERS = ("pg70", "panda")
DEFAULT_MODEL_NAME = "default"  # --model: what models/default.json ships (core.ranking.default)
HEURISTIC_MODEL = "heuristic"  # --model: the planner's own heuristic score


def _gripper(name: str) -> Any:
    from core.grasps import GripperSpec

    return GripperSpec.panda() if name == "panda" else GripperSpec.pg70()


def _sample_size(sample: str) -> int | None:
    if sample == "all":
        return None
    try:
        value = int(sample)
    except ValueError:
        raise GraspLabError(f"--sample: expected a positive integer or 'all', got {sample!r}") from None
    if value < 1:
        raise GraspLabError(f"--sample: expected a positive integer or 'all', got {sample!r}")
    return value


def _stderr_progress() -> Any:
    last = {"message": ""}

    def report(fraction: float, message: str) -> None:
        if message != last["message"]:
            print(f"[{100 * fraction:5.1f} %] {message}", file=sys.stderr)
            last["message"] = message

    return report


def resolve_model(model: str, manifest: Path | None = None) -> Path | None:
    """The model file ``--model`` names, or None for the planner's heuristic score.

    ``default`` is what the default-ranker manifest ships (:func:`core.ranking.default.default_ranker`:
    the trained model only if it beat the heuristic on the held-out eval, else the
    heuristic); ``heuristic`` is always the heuristic; anything else is a model file.

    Args:
        model: ``default``, ``heuristic`` or a model JSON path.
        manifest: the manifest to consult for ``default`` (None: ``models/default.json``).
    """
    from core.ranking.default import DEFAULT_MANIFEST, default_ranker

    if model == HEURISTIC_MODEL:
        return None
    if model == DEFAULT_MODEL_NAME:
        return default_ranker(manifest or DEFAULT_MANIFEST).model_path
    path = Path(model)
    if not path.is_file():
        raise GraspLabError(f"--model: {model}: no such model file (or 'default' / 'heuristic')")
    return path


def _default_note(model: str) -> str:
    """`` (the default: why)`` when ``--model default`` chose, else ""."""
    if model != DEFAULT_MODEL_NAME:
        return ""
    from core.ranking.default import default_ranker

    return f" (the default: {default_ranker().reason})"


def _model_scores(model_path: Path, grasps: Any) -> Any:
    """Scores of a saved ranker; its feature names must be the grasps' (else a one-line error)."""
    from core.ranking import load_model, score_grasps

    model = load_model(model_path, feature_names=grasps.feature_names)
    return score_grasps(model, grasps)  # the model's columns by name (issue 11)


def plan_json(scene_name: str, grasps: Any, top: int) -> dict[str, Any]:
    """The FORMATS.md plan object of the ``top`` best grasps (all when top == 0); ``kind`` per grasp."""
    from core.planners.gpa import candidate_kinds

    kinds = candidate_kinds(grasps)
    order = grasps.order()
    if top > 0:
        order = order[:top]
    return {
        "scene": scene_name,
        "planner": grasps.planner,
        "grasps": [
            {
                "key": str(grasps.keys[n]),
                "kind": str(kinds[n]),
                "T_world_grasp": grasps.T_world_grasp[n].tolist(),
                "width": float(grasps.width[n]),
                "score": float(grasps.scores[n]),
            }
            for n in order
        ],
    }


def _table(grasps: Any, top: int) -> str:
    from core.grasps import Prefilter

    order = grasps.order()
    if top > 0:
        order = order[:top]
    lines = [f"{'rank':>4}  {'key':<24} {'width mm':>8} {'score':>9}  prefilter"]
    for rank, n in enumerate(order, start=1):
        lines.append(
            f"{rank:>4}  {grasps.keys[n]:<24} {1000 * grasps.width[n]:8.1f} {grasps.scores[n]:9.4f}  "
            f"{Prefilter(int(grasps.prefilter[n])).name}"
        )
    return "\n".join(lines)


def plan(
    scene: str,
    /,
    top: int = 10,
    format: Literal["json", "table"] | None = None,
    save: Path | None = None,
    seed: int = 0,
    model: str = DEFAULT_MODEL_NAME,
    explain: str | None = None,
    sample: str = "10000",
    gripper: Literal["pg70", "panda"] = "pg70",
    scenes_dir: Path | None = None,
    adjust: Literal["none", "local", "global"] = "none",
    captures: int = 1,
    temporal: Literal["median", "mean", "mode"] = "median",
    planner: str = "edge_pairs",
    reasons: bool = False,
) -> int:
    """Plan grasps on a scene (edge pairs of seed 001 by default) and print them, best first.

    Stdout carries only the result (FORMATS.md plan JSON by default); progress and
    messages go to stderr. A scene without valid depth or edge points prints an
    empty grasp list.

    Args:
        scene: a scene folder, a native .npz, or the name of a shipped scene.
        top: how many grasps to print (0 = all).
        format: json (FORMATS.md plan output) or table; with --explain, text unless json.
        save: also write all candidates to this .npz (GraspSet.save_npz).
        seed: seed of the random pair sample.
        model: "default" (what models/default.json ships: the trained model only if it beat
            the heuristic on the held-out eval), "heuristic", or a model JSON.
        explain: print the inspector's content for the candidate with this key instead.
        sample: pairs to sample after the prefilter, or 'all'.
        gripper: pg70 (the seed's, 10-72 mm) or panda (0-80 mm).
        scenes_dir: an extra folder of scenes to look names up in.
        adjust: adjust the TOP best grasps on the scene's cloud (seed 004): local or global.
        captures: fuse the scene folder's first CAPTURES depth captures (depth_0.png ...) first (seed 003).
        temporal: how captures are fused per pixel: median, mean or mode.
        planner: a registered planner (edge_pairs, gpa, suction, three_finger, cluster, bbox, ...);
            the others print their own quality as the score and a line per object on stderr.
        reasons: GPA planners: also print on stderr every candidate considered, kept or dropped, and why.
    """
    from dataclasses import replace

    from core.planners.edge_pairs import PlannerConfig, to_jsonable
    from core.planners.edge_pairs import explain as explain_candidate
    from core.planners.edge_pairs import plan as plan_grasps
    from core.scene_io import load_any

    if top < 0:
        raise GraspLabError(f"--top: expected >= 0, got {top}")
    if planner != "edge_pairs":
        loaded = _with_captures(load_any(scene, scenes_dir), scene, scenes_dir, captures, temporal)
        return _plan_registered(planner, loaded, top, format, save, seed, adjust, gripper, reasons)
    model_path = resolve_model(model)
    loaded = _with_captures(load_any(scene, scenes_dir), scene, scenes_dir, captures, temporal)
    base = PlannerConfig(gripper=_gripper(gripper))
    config = replace(base, candidates=replace(base.candidates, sample_size=_sample_size(sample)))
    grasps = plan_grasps(loaded, config, seed=seed, progress=_stderr_progress())
    if len(grasps) == 0:
        print(f"scene {loaded.name!r}: no grasp candidates (see the warning above)", file=sys.stderr)
    if model_path is not None and len(grasps):
        grasps = grasps.with_scores(_model_scores(model_path, grasps))
    print(f"ranker: {model_path if model_path is not None else HEURISTIC_MODEL}{_default_note(model)}", file=sys.stderr)
    grasps = _adjusted(loaded, grasps, adjust, gripper, top, seed)
    if save is not None:
        path = grasps.save_npz(save)
        print(f"saved {len(grasps)} candidates to {path}", file=sys.stderr)
    if explain is not None:
        details = explain_candidate(loaded, grasps, explain, config)
        if format == "json":
            print(json.dumps(to_jsonable(details), indent=1))
            return 0
        from core.planners.edge_pairs import features_for_keys

        in_sample = explain in set(grasps.keys.tolist())
        single = grasps.subset([grasps.index_of(explain)]) if in_sample else features_for_keys(loaded, [explain], config)
        print(_explain_text(single, details, loaded.table_z, model_path))
        return 0
    if format == "table":
        print(_table(grasps, top))
    else:
        print(json.dumps(plan_json(loaded.name, grasps, top), indent=1))
    return 0


def _plan_registered(
    planner: str, loaded: Any, top: int, format: str | None, save: Path | None, seed: int,
    adjust: str = "none", gripper: str = "panda", reasons: bool = False,
) -> int:
    """``plan --planner NAME`` for any registered planner but edge pairs (through ``get_planner``)."""
    from core.planners import get_planner

    try:
        chosen = get_planner(planner)
    except ValueError as exc:
        raise GraspLabError(f"--planner: {exc}") from None
    if hasattr(chosen, "plan_with_report"):
        result = chosen.plan_with_report(loaded, seed=seed, progress=_stderr_progress())
        grasps = result.grasps
        for report in result.objects:
            print(report.summary(), file=sys.stderr)
        if reasons:
            from core.planners.gpa import reasons_text

            print(reasons_text(result.objects), file=sys.stderr)
    else:
        grasps = chosen.plan(loaded, seed=seed, progress=_stderr_progress())
    if len(grasps) == 0:
        print(f"scene {loaded.name!r}: no grasp candidates from {planner}", file=sys.stderr)
    grasps = _adjusted(loaded, grasps, adjust, gripper, top, seed)
    if save is not None:
        print(f"saved {len(grasps)} candidates to {grasps.save_npz(save)}", file=sys.stderr)
    if format == "table":
        print(_table(grasps, top))
    else:
        print(json.dumps(plan_json(loaded.name, grasps, top), indent=1))
    return 0


def _explain_text(single, details: dict[str, Any], table_z: float, model_path: Path | None = None) -> str:
    """The browser inspector's content for one candidate (a one-row GraspSet), as text, with the
    score's contributions under the ranker used (the heuristic without a model)."""
    from app.contributions import breakdown_of
    from app.inspector_text import UNLABELED, explanation_text, summary_rows
    from app.records import Explanation

    model = None
    if model_path is not None:
        from core.ranking import load_model

        model = load_model(model_path)
    name = model_path.name if model_path is not None else HEURISTIC_MODEL
    breakdown = breakdown_of(name, model, single.features[0], single.feature_names)
    return explanation_text(
        summary_rows(single, 0, UNLABELED, None, table_z), Explanation.from_core(details, table_z), breakdown
    )


def _band(band: Any, unit: str) -> str:
    if not band:
        return "-"
    scale = 1000.0 if unit == "m" else 1.0
    shown = "mm" if unit == "m" else unit
    return " ".join(f"[{lo * scale:g}, {hi * scale:g}]" for lo, hi in band) + f" {shown}"


def features(
    list: bool = False,
    gripper: Literal["pg70", "panda"] = "pg70",
    format: Literal["table", "json"] = "table",
) -> int:
    """Describe the 42 edge-pair features (seed 001 §3.4) and their indicator bands.

    Args:
        list: print the feature registry.
        gripper: gripper whose widths set the bands: pg70 or panda.
        format: table or json.
    """
    from core.candidates import CandidateConfig
    from core.features import FeatureConfig, feature_registry
    from core.planners.edge_pairs import to_jsonable

    if not list:
        raise GraspLabError("features: nothing to do; pass --list to print the feature registry")
    registry = feature_registry(_gripper(gripper), FeatureConfig(), CandidateConfig())
    if format == "json":
        print(json.dumps(to_jsonable([info.__dict__ for info in registry]), indent=1))
        return 0
    lines = [f"{'#':>2}  {'name':<34} {'group':<13} {'unit':<5} {'read':<4} {'green':<22} {'yellow':<22} meaning"]
    for info in registry:
        lines.append(
            f"{info.index:>2}  {info.name:<34} {info.group:<13} {info.unit:<5} "
            f"{'yes' if info.interpretable else 'no':<4} {_band(info.green, info.unit):<22} "
            f"{_band(info.yellow, info.unit):<22} {info.meaning}"
        )
    print("\n".join(lines))
    return 0


def _with_captures(loaded: Any, scene_arg: str, scenes_dir: Path | None, captures: int, temporal: str) -> Any:
    """``--captures K --temporal F``: the scene with its folder's first K captures fused (seed 003 §4.3)."""
    from core.captures import scene_with_captures
    from core.scene_io import resolve_scene

    if captures < 1:
        raise GraspLabError(f"--captures: expected at least 1, got {captures}")
    if captures == 1:
        return loaded
    try:
        return scene_with_captures(loaded, resolve_scene(scene_arg, scenes_dir), captures, temporal)
    except ValueError as exc:
        raise GraspLabError(str(exc)) from None


def _adjusted(loaded: Any, grasps: Any, adjust: str, gripper: str, top: int, seed: int) -> Any:
    """``--adjust local|global``: the TOP best grasps adjusted on the scene's cloud (seed 004), through get_stage."""
    from core.planners import get_stage

    if adjust == "none" or len(grasps) == 0 or grasps.kind != "two_finger":
        return grasps
    stage = get_stage(f"adjust_{adjust}", gripper=_gripper(gripper), limit=top if top > 0 else None)
    adjusted = stage.apply(loaded, grasps, seed=seed)
    statuses = [result.status for result in stage.results.values()]
    counts = ", ".join(f"{s} {statuses.count(s)}" for s in sorted(set(statuses)))
    print(f"adjust_{adjust}: {len(statuses)} grasps ({counts})", file=sys.stderr)
    return adjusted
