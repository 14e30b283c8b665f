"""Clutter-removal evaluation: VGN's two figures, execution noise, the failure gallery, and
the same numbers on every backend."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from core.scene_io import load_npz
from sim.evaluate import EvalConfig, evaluate, executed_pose, rank_order, summarize
from sim.perturb import parse_pose_noise
from sim.robot import pose_error
from tests.sim.conftest import top_down_grasp

GRASPLAB = str(Path(sys.executable).parent / "grasplab")
TIMING = ("plan_s", "sim_s")


def _row(rnd: int, attempt: int, reason: str, total: int) -> dict:
    return {"round": rnd, "attempt": attempt, "scene": f"s{rnd}", "key": "k", "success": reason == "success",
            "reason": reason, "sentence": "", "objects_left": 0, "noise_mm": 0.0, "noise_deg": 0.0,
            "plan_s": 0.0, "sim_s": 0.0, "objects_total": total}


def test_success_and_declutter_rates_by_hand() -> None:
    # Round 0 (5 objects): 3 successes, a slip, a wrong object lifted -> 4 removed.
    # Round 1 (5 objects): a collision, an empty close, then 2 in a row: stop -> 0 removed.
    # Round 2 (5 objects): the planner found nothing: no attempt, 0 removed.
    rows = [
        _row(0, 0, "success", 5), _row(0, 1, "slipped", 5), _row(0, 2, "success", 5),
        _row(0, 3, "wrong_object", 5), _row(0, 4, "success", 5),
        _row(1, 0, "collision", 5), _row(1, 1, "empty", 5),
        _row(2, 0, "no_candidates", 5),
    ]
    summary = summarize(rows, EvalConfig(rounds=3))
    assert summary["rounds"] == 3 and summary["attempts"] == 7 and summary["successes"] == 3
    assert summary["success_rate"] == pytest.approx(3 / 7, abs=1e-6)
    assert summary["objects_placed"] == 15 and summary["objects_removed"] == 4
    assert summary["declutter_rate"] == pytest.approx(4 / 15, abs=1e-6)
    assert summary["reasons"] == {"collision": 1, "empty": 1, "no_candidates": 1, "slipped": 1, "success": 3,
                                  "wrong_object": 1}


def test_config_rejects_unknown_ranker_planner_and_noise() -> None:
    with pytest.raises(ValueError, match=r"EvalConfig\.ranker"):
        EvalConfig(ranker="no_such_model.json")
    with pytest.raises(ValueError, match=r"EvalConfig\.planner: unknown planner 'nope'"):
        EvalConfig(planner="nope")
    with pytest.raises(ValueError, match=r"EvalConfig\.pose_noise"):
        EvalConfig(pose_noise=(3.0, 3.0))  # 3 m: millimetres typed as metres
    with pytest.raises(ValueError, match=r"EvalConfig\.objects_per_round"):
        EvalConfig(objects_per_round=0)


def test_marked_candidates_never_rank_above_unmarked_ones() -> None:
    from core.grasps import GraspSet

    n = 6
    grasps = GraspSet(
        planner="t", kind="two_finger", keys=np.array([f"k{i}" for i in range(n)]),
        T_world_grasp=np.tile(np.eye(4), (n, 1, 1)), width=np.full(n, 0.05),
        contacts_world=np.zeros((n, 2, 3)), contacts_px=np.zeros((n, 2, 2), np.int32),
        features=np.zeros((n, 0), np.float32), feature_names=(), quality=np.zeros(n),
        scores=np.array([9.0, 1.0, 8.0, np.nan, 2.0, 3.0]), prefilter=np.array([2, 0, 6, 0, 0, 1], np.int8),
    )
    order = rank_order(grasps, "heuristic", np.random.default_rng(0))
    assert order.tolist() == [4, 1, 3, 0, 2, 5]  # OK by score (NaN last), then the marked by score
    for seed in range(5):  # also under the random ranker
        shuffled = rank_order(grasps, "random", np.random.default_rng(seed)).tolist()
        assert set(shuffled[:3]) == {1, 3, 4}


@pytest.mark.parametrize(("text", "expected"), [("0.003,3", (0.003, 3.0)), ("0,0", (0.0, 0.0)), (" 0.01 , 10", (0.01, 10.0))])
def test_pose_noise_parses(text: str, expected: tuple[float, float]) -> None:
    assert parse_pose_noise(text) == expected


@pytest.mark.parametrize("text", ["abc", "0.003", "0.003,3,1", "-0.001,3", "0.003,-1", "nan,3", "0.003,inf", "3,3", ""])
def test_pose_noise_rejects_bad_values(text: str) -> None:
    with pytest.raises(ValueError, match=r"M,DEG|M \(RMS metres\)|DEG \(RMS degrees\)"):
        parse_pose_noise(text)


@pytest.mark.parametrize(("flag", "value", "named"), [
    ("--pose-noise", "abc", "--pose-noise"), ("--pose-noise", "3,3", "--pose-noise"),
    ("--rounds", "0", "--rounds"), ("--objects", "0", "--objects"), ("--planner", "nope", "--planner"),
])
def test_eval_cli_bad_values_are_one_line_naming_the_flag(flag: str, value: str, named: str, tmp_path: Path) -> None:
    run = subprocess.run([GRASPLAB, "eval", flag, value, "--out", str(tmp_path)], capture_output=True, text=True)
    assert run.returncode == 2 and run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"grasplab: error: eval: {named}: "), run.stderr
    assert not any(tmp_path.iterdir())  # nothing was run


def test_execution_noise_is_seeded_per_attempt_and_has_its_rms() -> None:
    T = top_down_grasp(0.5, 0.0, 0.05)
    noisy = EvalConfig(pose_noise=(0.003, 3.0), seed=4)
    assert np.array_equal(executed_pose(EvalConfig(), 0, 0, T), T)  # no noise: the grasp itself
    first = executed_pose(noisy, 2, 1, T)
    assert np.array_equal(first, executed_pose(EvalConfig(pose_noise=(0.003, 3.0), seed=4), 2, 1, T))
    assert not np.allclose(first, executed_pose(EvalConfig(pose_noise=(0.003, 3.0), seed=5), 2, 1, T))
    assert not np.allclose(first, executed_pose(noisy, 2, 2, T))  # each attempt its own draw
    assert not np.allclose(first, executed_pose(noisy, 3, 1, T))  # each round too
    errors = np.array([pose_error(T, executed_pose(noisy, r, a, T)) for r in range(100) for a in range(20)])
    assert np.sqrt(np.mean(errors[:, 0] ** 2)) == pytest.approx(0.003, rel=0.05)
    assert np.degrees(np.sqrt(np.mean(errors[:, 1] ** 2))) == pytest.approx(3.0, rel=0.05)


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_two_rounds_same_summary_in_process_and_in_a_pool(tmp_path: Path) -> None:
    config: dict[str, Any] = dict(kind="single", rounds=2, seed=0, mode="floating", max_attempts=3, settle_steps=60)
    local = evaluate(EvalConfig(**config), tmp_path / "local")
    pooled = evaluate(EvalConfig(**config, workers=2), tmp_path / "pool")
    for summary in (local, pooled):
        summary["config"].pop("workers")
    assert local == pooled
    assert local["attempts"] >= 2 and local["rounds"] == 2 and local["objects_placed"] == 2
    name = "attempts_single_heuristic_floating.csv"
    strip = [{k: v for k, v in row.items() if k not in TIMING} for row in _rows(tmp_path / "local" / name)]
    assert strip == [{k: v for k, v in row.items() if k not in TIMING} for row in _rows(tmp_path / "pool" / name)]
    csv_text = (tmp_path / "local" / name).read_text()
    assert csv_text.splitlines()[0].startswith("round,attempt,scene,key,success,reason,sentence")
    saved = json.loads((tmp_path / "local" / "summary_single_heuristic_floating.json").read_text())
    assert saved["success_rate"] == local["success_rate"] and saved["declutter_rate"] == local["declutter_rate"]
    chart = cv2.imread(str(tmp_path / "local" / "chart.png"))
    assert chart is not None and chart.shape[0] > 100


GALLERY_SEED = 1


@pytest.fixture(scope="module")
def random_pile_eval(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    """One floating-hand pile round under the random ranker, 3 attempts at most.

    Seed 1: its first attempt fails (seed 0's pile is now cleared 5 of 5 even by the random ranker).
    """
    out = tmp_path_factory.mktemp("gallery_eval")
    config = EvalConfig(kind="pile", rounds=1, seed=GALLERY_SEED, ranker="random", mode="floating", max_attempts=3)
    return evaluate(config, out), out


def test_a_pile_round_places_five_objects(random_pile_eval: tuple[dict[str, Any], Path]) -> None:
    summary, out = random_pile_eval
    assert summary["objects_placed"] == 5
    assert {row["objects_total"] for row in _rows(out / "attempts_pile_random_floating.csv")} == {"5"}


def test_gallery_has_every_failure_with_its_scene_and_commands(random_pile_eval: tuple[dict[str, Any], Path]) -> None:
    summary, out = random_pile_eval
    attempts = _rows(out / "attempts_pile_random_floating.csv")
    failed = [row for row in attempts if row["success"] == "False"]
    assert failed, "the random ranker is expected to fail at least once in 3 attempts on a pile"
    gallery = out / "gallery"
    entries = _rows(gallery / "gallery.csv")
    assert summary["gallery"] == {"failures": len(failed), "shown": len(failed), "limit": 50}
    assert [(e["round"], e["attempt"], e["key"], e["reason"], e["sentence"]) for e in entries] == [
        (r["round"], r["attempt"], r["key"], r["reason"], r["sentence"]) for r in failed
    ]
    readme = (gallery / "README.md").read_text()
    for entry in entries:
        scene_path = gallery / entry["scene_file"]
        # the plan's seed goes with the key (a key names a candidate of that seed's plan)
        assert entry["serve"] == f"grasplab serve --scene {scene_path} --select {entry['key']} --seed {GALLERY_SEED}"
        assert entry["serve"] in readme and entry["sentence"] in readme
        scene = load_npz(scene_path)
        assert scene.name == attempts[0]["scene"] and len(scene.objects) == int(
            next(r for r in attempts if r["attempt"] == entry["attempt"])["objects_left"]
        )
    assert f"{len(failed)} failures, {len(failed)} shown" in readme


def test_a_gallery_failure_replays_the_same_in_grasplab_sim(random_pile_eval: tuple[dict[str, Any], Path]) -> None:
    """The saved scene is the one planned on: re-running its candidate gives the same outcome."""
    _, out = random_pile_eval
    entry = _rows(out / "gallery" / "gallery.csv")[0]
    assert entry["sim"].startswith("grasplab sim ")
    run = subprocess.run([GRASPLAB, *entry["sim"].split()[1:]], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert (result["reason"], result["sentence"]) == (entry["reason"], entry["sentence"])


def test_gallery_is_capped_and_says_so(tmp_path: Path) -> None:
    config = EvalConfig(kind="pile", rounds=1, seed=0, ranker="random", mode="floating", max_attempts=3,
                        gallery_limit=0, pose_noise=(0.05, 45.0))
    summary = evaluate(config, tmp_path)
    assert summary["config"]["pose_noise"] == (0.05, 45.0)
    assert summary["gallery"]["failures"] >= 1 and summary["gallery"]["shown"] == 0
    stem = "pile_random_floating_noise50mm45deg"
    assert (tmp_path / f"summary_{stem}.json").is_file()
    assert json.loads((tmp_path / f"summary_{stem}.json").read_text())["config"]["pose_noise"] == [0.05, 45.0]
    assert not list((tmp_path / "gallery").glob("*.npz"))
    readme = (tmp_path / "gallery" / "README.md").read_text()
    assert "capped at the first 0" in readme and "pose noise 0.05 m / 45° RMS" in readme
    rows = _rows(tmp_path / f"attempts_{stem}.csv")
    assert all(float(row["noise_mm"]) > 0 for row in rows)


def test_eval_table_prints_both_figures_and_the_noise(
    random_pile_eval: tuple[dict[str, Any], Path], tmp_path: Path
) -> None:
    summary, _ = random_pile_eval
    noisy = json.loads(json.dumps(summary))
    noisy["config"]["pose_noise"] = [0.003, 3.0]
    for name, s in (("summary_a.json", summary), ("summary_b.json", noisy)):
        (tmp_path / name).write_text(json.dumps(s))
    script = Path(__file__).resolve().parents[2] / "scripts" / "eval_table.py"
    run = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert "success rate" in lines[0] and "declutter rate" in lines[0] and "pose noise" in lines[0]
    success = f"{100 * summary['success_rate']:.1f} % ({summary['successes']}/{summary['attempts']})"
    declutter = f"{100 * summary['declutter_rate']:.1f} % ({summary['objects_removed']}/5)"
    assert lines[2].startswith("| pile | edge_pairs | random | floating | none |")
    assert lines[3].startswith("| pile | edge_pairs | random | floating | 3 mm / 3° |")
    assert all(success in line and declutter in line for line in lines[2:])
