"""`grasplab sim --adjust local|global [--adjust-view near|head]` end to end (clean stdout JSON)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.planners.adjust import COST_TERMS
from core.scene_io import save_scene
from tests.sim.conftest import top_down_grasp
from tests.utils import box_scene

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*GRASPLAB, *args], capture_output=True, text=True, timeout=300,
                          cwd=Path(__file__).resolve().parents[2])


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("adjust_cli")
    scene_dir = save_scene(box_scene(), folder / "box")
    T = top_down_grasp(0.012, 0.01, 0.03)  # off the cube's centre
    plan = {"scene": "box", "planner": "edge_pairs",
            "grasps": [{"key": "edge:1,1:2,2", "kind": "two_finger", "T_world_grasp": T.tolist(), "width": 0.07, "score": 1.0}]}
    path = folder / "plan.json"
    path.write_text(json.dumps(plan))
    return scene_dir, path


@pytest.mark.parametrize(("search", "view"), [("local", "near"), ("global", "head")])
def test_sim_adjusts_before_running_and_reports_the_terms(plan_file, search: str, view: str):
    scene_dir, plan = plan_file
    result = _run("sim", str(scene_dir), "--plan", str(plan), "--top", "1", "--mode", "floating",
                  "--adjust", search, "--adjust-view", view)
    assert result.returncode == 0, result.stderr
    entry = json.loads(result.stdout)["grasps"][0]
    adjustment = entry["adjustment"]
    assert adjustment["view"] == view and adjustment["search"] == search
    assert adjustment["status"] == "adjusted", adjustment["reason"]
    assert set(adjustment["terms_after"]) == set(COST_TERMS)
    T = np.array(adjustment["T_adjusted"])
    assert np.linalg.norm(T[:2, 3]) < np.linalg.norm([0.012, 0.01])  # moved towards the cube's centre
    assert entry["reason"] in ("success", "slipped", "collision", "empty", "unreachable", "wrong_object")


def test_sim_without_adjust_has_no_adjustment(plan_file):
    scene_dir, plan = plan_file
    result = _run("sim", str(scene_dir), "--plan", str(plan), "--top", "1", "--mode", "floating")
    assert result.returncode == 0, result.stderr
    assert "adjustment" not in json.loads(result.stdout)["grasps"][0]
