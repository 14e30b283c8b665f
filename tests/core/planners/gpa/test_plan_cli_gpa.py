"""`grasplab plan --planner gpa|suction|...` end to end, in a subprocess (clean stdout)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from core.scene_io import save_scene
from tests.core.planners.gpa.shapes import Ball, Cuboid, render_shapes

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*GRASPLAB, *args], capture_output=True, text=True, timeout=180,
                          cwd=Path(__file__).resolve().parents[4])


@pytest.fixture(scope="module")
def two_objects(tmp_path_factory) -> Path:
    scene = render_shapes((Cuboid(0.0, 0.0, (0.05, 0.05, 0.05)), Ball(0.1, 0.05, 0.025)), name="two")
    return save_scene(scene, tmp_path_factory.mktemp("scenes") / "two")


def test_plan_gpa_prints_kind_per_grasp_and_a_line_per_object(two_objects: Path) -> None:
    done = _run("plan", str(two_objects), "--planner", "gpa", "--top", "0")
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)
    assert plan["planner"] == "gpa"
    kinds = {g["kind"] for g in plan["grasps"]}
    assert kinds == {"suction", "three_finger"}
    assert all(g["key"].startswith("gpa:") for g in plan["grasps"])
    assert plan["grasps"][0]["kind"] == "suction"  # the box is picked first
    assert "object 1: pick #1" in done.stderr and "object 2: pick #2" in done.stderr
    assert "three_finger: round" in done.stderr


@pytest.mark.parametrize("planner, kind", [("suction", "suction"), ("bbox", "two_finger")])
def test_plan_single_mode_planners(two_objects: Path, planner: str, kind: str) -> None:
    done = _run("plan", str(two_objects), "--planner", planner, "--top", "3")
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)
    assert plan["planner"] == planner and len(plan["grasps"]) == 3
    assert {g["kind"] for g in plan["grasps"]} == {kind}


def test_plan_unknown_planner_is_one_line(two_objects: Path) -> None:
    done = _run("plan", str(two_objects), "--planner", "nope")
    assert done.returncode != 0 and done.stdout == ""
    assert "--planner" in done.stderr and "gpa" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("planner", ["gpa", "suction", "three_finger", "cluster", "bbox"])
def test_each_planner_runs_from_the_cli_on_a_shipped_pile(planner: str) -> None:
    done = _run("plan", "pile_001", "--planner", planner, "--top", "0")
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)  # stdout is the JSON only
    assert plan["scene"] == "pile_001" and plan["planner"] == planner
    assert all(g["kind"] in ("suction", "three_finger", "two_finger") for g in plan["grasps"])
    objects = [line for line in done.stderr.splitlines() if line.startswith("object ")]
    assert objects and all("kept" in line or "not planned" in line for line in objects)


def test_plan_reasons_prints_why_each_candidate_was_kept_or_dropped(two_objects: Path) -> None:
    done = _run("plan", str(two_objects), "--planner", "gpa", "--top", "0", "--reasons")
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)  # stdout stays the plan JSON
    lines = [line for line in done.stderr.splitlines() if line.startswith("object ") and "  kept: " in line]
    kept_keys = {line.split()[3] for line in lines}
    assert kept_keys == {g["key"] for g in plan["grasps"]}
    assert any("  dropped: " in line for line in done.stderr.splitlines())
    assert "object 2 three_finger: gpa:ftf:2:" in done.stderr
