"""`plan`, `serve` and `eval` rank with what the default-ranker manifest ships (issue 11 §3)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from app.commands.plan import resolve_model
from app.commands.serve import served_models
from core.errors import GraspLabError
from core.ranking.default import DEFAULT_MODEL_FILE, default_ranker, write_manifest
from core.scene_io import save_scene
from tests.core.synthetic import box_on_table

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def _plan(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*GRASPLAB, "plan", *args], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[2])


def _manifest(tmp_path: Path, model_rate: float) -> Path:
    """A manifest beside a copy of the shipped model file, with a recorded eval (heuristic 0.8)."""
    shutil.copy(DEFAULT_MODEL_FILE, tmp_path / "default_ranker.json")
    manifest = tmp_path / "default.json"
    write_manifest({"single": {"heuristic": 0.8, "model": model_rate}}, "default_ranker.json", manifest)
    return manifest


def test_default_resolves_to_the_model_only_when_the_manifest_ships_it(tmp_path: Path) -> None:
    assert resolve_model("default", manifest=tmp_path / "absent.json") is None  # no manifest: heuristic
    better = _manifest(tmp_path, 0.9)
    assert resolve_model("default", manifest=better) == tmp_path / "default_ranker.json"
    worse = _manifest(tmp_path, 0.7)
    assert resolve_model("default", manifest=worse) is None
    assert resolve_model("heuristic", manifest=better) is None
    model = tmp_path / "m.json"
    model.write_text("{}")
    assert resolve_model(str(model)) == model
    with pytest.raises(GraspLabError, match=r"--model: .*nope\.json"):
        resolve_model(str(tmp_path / "nope.json"))


def test_serve_offers_the_shipped_model_only_when_the_manifest_ships_it(tmp_path: Path) -> None:
    mine = tmp_path / "mine.json"
    better = _manifest(tmp_path, 0.9)
    assert served_models((), manifest=better) == (tmp_path / "default_ranker.json",)
    assert served_models((), default_model=False, manifest=better) == ()
    assert served_models((mine,), manifest=better) == (mine,)
    worse = _manifest(tmp_path, 0.7)
    assert served_models((), manifest=worse) == ()


def test_a_model_changed_after_its_eval_is_not_the_default(tmp_path: Path) -> None:
    manifest = _manifest(tmp_path, 0.9)
    model = tmp_path / "default_ranker.json"
    model.write_text(model.read_text().replace("{", "{ ", 1))  # same content, other bytes
    assert resolve_model("default", manifest=manifest) is None
    assert "changed since it was evaluated" in default_ranker(manifest).reason


def test_plan_ranks_with_the_shipped_default(tmp_path: Path) -> None:
    from dataclasses import replace

    from core.planners.edge_pairs import PlannerConfig, plan

    shipped = default_ranker()
    box = save_scene(box_on_table(0.05), tmp_path / "box")
    default = _plan(str(box), "--sample", "500", "--top", "0")
    assert default.returncode == 0, default.stderr
    assert f"ranker: {shipped.label} (the default: {shipped.reason})" in default.stderr
    heuristic = _plan(str(box), "--sample", "500", "--top", "0", "--model", "heuristic")
    assert heuristic.returncode == 0 and "ranker: heuristic\n" in heuristic.stderr
    # Oracle: the planner's candidates scored outside the CLI (the model's columns by name).
    config = PlannerConfig()
    config = replace(config, candidates=replace(config.candidates, sample_size=500))
    grasps = plan(box_on_table(0.05), config, seed=0)
    expected_scores = grasps.scores
    if shipped.model_path is not None:
        from core.ranking import load_model, score_grasps

        expected_scores = score_grasps(load_model(shipped.model_path), grasps)
    expected = {str(k): float(s) for k, s in zip(grasps.keys, expected_scores)}
    got = {g["key"]: g["score"] for g in json.loads(default.stdout)["grasps"]}
    assert got.keys() == expected.keys()
    assert all(got[k] == pytest.approx(expected[k], rel=1e-9, abs=1e-12) for k in got)
    heuristic_scores = {g["key"]: g["score"] for g in json.loads(heuristic.stdout)["grasps"]}
    assert heuristic_scores == {str(k): float(s) for k, s in zip(grasps.keys, grasps.scores)}
