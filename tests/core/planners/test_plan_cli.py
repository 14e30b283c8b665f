"""`grasplab plan` and `grasplab features --list` end to end, in a subprocess (clean stdout)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.features.clearance import ALL_FEATURE_NAMES
from core.grasps import GraspSet
from core.scene_io import save_scene
from tests.core.synthetic import box_on_table

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*GRASPLAB, *args], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[3])


@pytest.fixture(scope="module")
def box_dir(tmp_path_factory) -> Path:
    return save_scene(box_on_table(0.05), tmp_path_factory.mktemp("scenes") / "box")


def test_plan_json_round_trip(box_dir: Path, tmp_path: Path) -> None:
    saved = tmp_path / "grasps.npz"
    result = _run("plan", str(box_dir), "--top", "5", "--sample", "3000", "--save", str(saved))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)  # stdout is exactly one JSON object
    assert set(data) == {"scene", "planner", "grasps"} and data["planner"] == "edge_pairs"
    assert len(data["grasps"]) == 5
    grasps = GraspSet.load_npz(saved)
    scores = [g["score"] for g in data["grasps"]]
    assert scores == sorted(scores, reverse=True)
    for entry in data["grasps"]:
        assert set(entry) == {"key", "kind", "T_world_grasp", "width", "score"}
        T = np.array(entry["T_world_grasp"])
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0])
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])
        n = grasps.index_of(entry["key"])
        contacts = grasps.contacts_world[n]
        # The TCP is the contacts' midpoint moved the fitted depth down the approach.
        depth = grasps.features[n, grasps.feature_names.index("grasp_depth")] / 1000
        np.testing.assert_allclose(T[:3, 3], contacts.mean(axis=0) + depth * R[:, 2], atol=1e-6)
        # The width is the Panda hand's fitted opening: at least the contacts' distance, at most 80 mm.
        assert np.linalg.norm(contacts[1] - contacts[0]) <= entry["width"] <= 0.080 + 1e-9
        assert entry["width"] == pytest.approx(grasps.width[n])
    assert data["grasps"][0]["key"] == grasps.keys[grasps.order()[0]]


def test_plan_explain_and_table(box_dir: Path) -> None:
    key = "edge:293,240:347,240"
    result = _run("plan", str(box_dir), "--sample", "500", "--explain", key, "--format", "json")
    assert result.returncode == 0, result.stderr
    details = json.loads(result.stdout)
    assert details["key"] == key and len(details["features"]) == len(ALL_FEATURE_NAMES)  # the 42 + clearance
    assert details["width"] == pytest.approx(0.080)  # the opening: nothing beside the box
    distance = next(f["value"] for f in details["features"] if f["name"] == "dist_3d_euclidean")
    assert distance == pytest.approx(0.05, abs=0.002)  # the contacts' distance
    table = _run("plan", str(box_dir), "--sample", "500", "--top", "3", "--format", "table")
    assert table.returncode == 0 and len(table.stdout.strip().splitlines()) == 4


def test_plan_on_a_scene_without_depth_is_a_one_line_error(tmp_path: Path) -> None:
    scene = box_on_table(0.05)
    blank = save_scene(scene.with_depth(np.zeros(scene.shape, dtype=np.float32)), tmp_path / "blank")
    result = _run("plan", str(blank))
    assert result.returncode == 2 and result.stdout == ""  # bad input at the door (issue 12 §3)
    assert "depth.png" in result.stderr and "no valid depth" in result.stderr and "Traceback" not in result.stderr


def test_bad_arguments_exit_2_with_one_line(box_dir: Path) -> None:
    result = _run("plan", str(box_dir), "--explain", "edge:1,1:0,0")
    assert result.returncode == 2 and "edge:1,1:0,0" in result.stderr and "Traceback" not in result.stderr
    result = _run("plan", str(box_dir), "--sample", "zero")
    assert result.returncode == 2 and "--sample" in result.stderr


def test_features_list_prints_the_registry() -> None:
    result = _run("features", "--list")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 43 and "angle_depth_sobel_c1_peak1" in lines[1]
    assert "[15, 72] mm" in result.stdout  # the PG-70 width band


def test_plan_scores_with_a_saved_model(box_dir: Path, tmp_path: Path) -> None:
    from core.features import FEATURE_NAMES
    from core.ranking import HeuristicRanker, save_model

    rng = np.random.default_rng(0)
    X = rng.uniform(0, 1, (12, len(FEATURE_NAMES)))
    model = HeuristicRanker().fit(X, np.tile([0, 1, 2], 4), np.zeros(12, dtype=int), feature_names=FEATURE_NAMES)
    path = save_model(model, tmp_path / "model.json")
    with_model = _run("plan", str(box_dir), "--sample", "500", "--model", str(path))
    without = _run("plan", str(box_dir), "--sample", "500", "--model", "heuristic")
    assert with_model.returncode == 0, with_model.stderr
    # The heuristic ranker reproduces the planner's own heuristic scores.
    assert json.loads(with_model.stdout) == json.loads(without.stdout)
    # Columns are taken by name: another order scores the same; a missing column is an error.
    reordered = HeuristicRanker().fit(X[:, ::-1], np.tile([0, 1, 2], 4), np.zeros(12, dtype=int),
                                      feature_names=FEATURE_NAMES[::-1])
    again = _run("plan", str(box_dir), "--sample", "500", "--model", str(save_model(reordered, tmp_path / "r.json")))
    assert json.loads(again.stdout) == json.loads(without.stdout)
    renamed = HeuristicRanker().fit(np.c_[X, X[:, :1]], np.tile([0, 1, 2], 4), np.zeros(12, dtype=int),
                                    feature_names=(*FEATURE_NAMES, "not_a_feature"))
    wrong = save_model(renamed, tmp_path / "bad.json")
    result = _run("plan", str(box_dir), "--sample", "500", "--model", str(wrong))
    assert result.returncode == 2 and "bad.json" in result.stderr and "not_a_feature" in result.stderr
