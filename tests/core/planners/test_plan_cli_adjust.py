"""`grasplab plan --adjust local|global` and `--captures K --temporal F` end to end (clean stdout JSON)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.captures import save_captures
from core.scene_io import save_scene
from tests.core.synthetic import box_on_table

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*GRASPLAB, *args], capture_output=True, text=True, timeout=300,
                          cwd=Path(__file__).resolve().parents[3])


@pytest.fixture(scope="module")
def box_dir(tmp_path_factory) -> Path:
    scene = box_on_table(0.05, width=320, height=240, focal=300.0)
    folder = save_scene(scene, tmp_path_factory.mktemp("scenes") / "box")
    rng = np.random.default_rng(0)
    save_captures(folder, scene.depth + rng.normal(0.0, 0.002, size=(5, *scene.shape)), scene.depth_scale)
    return folder


def _plan(*args: str) -> dict:
    result = _run("plan", *args)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_adjust_keeps_keys_and_order_and_moves_poses(box_dir: Path):
    common = (str(box_dir), "--top", "3", "--sample", "2000", "--gripper", "panda", "--model", "heuristic")
    plain = _plan(*common)
    adjusted = _plan(*common, "--adjust", "local")
    assert [g["key"] for g in plain["grasps"]] == [g["key"] for g in adjusted["grasps"]]
    assert [g["score"] for g in plain["grasps"]] == [g["score"] for g in adjusted["grasps"]]
    moved = [not np.allclose(a["T_world_grasp"], b["T_world_grasp"]) for a, b in zip(plain["grasps"], adjusted["grasps"])]
    assert any(moved)


def test_captures_are_fused_before_planning(box_dir: Path):
    for fusion in ("median", "mean", "mode"):
        data = _plan(str(box_dir), "--top", "2", "--sample", "2000", "--captures", "5", "--temporal", fusion, "--model", "heuristic")
        assert len(data["grasps"]) == 2


def test_too_many_captures_is_one_line_naming_the_file(box_dir: Path):
    result = _run("plan", str(box_dir), "--captures", "9")
    assert result.returncode != 0
    assert "depth_5.png" in result.stderr and "Traceback" not in result.stderr
