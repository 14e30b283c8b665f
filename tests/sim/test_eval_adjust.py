"""Adjustment inside an attempt (seed 004 in the eval): which view sees the execution error, and eval --adjust."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import run
from core.transforms import make_transform
from sim.evaluate import EvalConfig, execution_error, run_round
from sim.hand_camera import HandCameraConfig, adjusted_attempt
from sim.world import World
from tests.sim.conftest import top_down_grasp

CAMERA = HandCameraConfig(width=240, height=180)
ERROR = make_transform(t=[0.0, 0.012, 0.0])  # 12 mm along the closing axis, in the grasp frame


def test_the_near_view_sees_the_execution_error_and_takes_it_back(box_world: World):
    T = top_down_grasp(0.0, 0.0, 0.03)
    T_run, width, summary = adjusted_attempt(box_world, T, 0.06, ERROR, "local", "near", camera=CAMERA)
    erred = T @ ERROR
    assert summary["status"] == "adjusted" and summary["view"] == "near"
    assert abs(T_run[1, 3]) < abs(erred[1, 3]) - 0.003  # back towards the cube's centre across the fingers
    assert summary["shift_mm"] == pytest.approx(1000 * np.linalg.norm(T_run[:3, 3] - erred[:3, 3]), abs=1e-3)
    assert width > 0


def test_the_head_view_cannot_see_the_error_it_lands_on_the_adjusted_pose(box_world: World):
    T = top_down_grasp(0.0, 0.0, 0.03)
    T_run, _, summary = adjusted_attempt(box_world, T, 0.06, ERROR, "local", "head")
    assert summary["view"] == "head"
    assert np.allclose(T_run, np.asarray(summary["T_adjusted"]) @ ERROR)


def test_eval_config_checks_the_adjustment_and_names_it_in_the_stem():
    with pytest.raises(ValueError, match=r"EvalConfig\.adjust: "):
        EvalConfig(adjust="sideways")
    with pytest.raises(ValueError, match=r"EvalConfig\.adjust_view: "):
        EvalConfig(adjust="local", adjust_view="tail")
    config = EvalConfig(kind="single", pose_noise=(0.005, 5.0), adjust="global", adjust_view="head")
    assert config.stem.endswith("noise5mm5deg_adjust_global_head")
    assert EvalConfig().stem == "pile_heuristic_arm"


def test_an_adjusted_round_records_each_attempts_adjustment():
    config = EvalConfig(kind="single", rounds=1, mode="floating", pose_noise=(0.005, 5.0), adjust="local",
                        max_attempts=1, settle_steps=0)
    plain = run_round(EvalConfig(kind="single", rounds=1, mode="floating", pose_noise=(0.005, 5.0),
                                 max_attempts=1, settle_steps=0), 0).rows[0]
    row = run_round(config, 0).rows[0]
    assert row["key"] == plain["key"]  # same plan, same noise
    assert (row["noise_mm"], row["noise_deg"]) == (plain["noise_mm"], plain["noise_deg"])
    assert row["adjust_status"] in ("adjusted", "unchanged", "no_contact", "no_points")
    assert isinstance(row["adjust_mm"], float) and plain["adjust_status"] == ""
    assert np.allclose(execution_error(config, 0, 0), execution_error(config, 0, 0))


def test_eval_cli_takes_adjust(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    code = run(["eval", "--kind", "single", "--rounds", "1", "--max-attempts", "1", "--mode", "floating",
                "--adjust", "local", "--adjust-view", "head", "--out", str(tmp_path)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0
    assert summary["config"]["adjust"] == "local" and summary["config"]["adjust_view"] == "head"
    assert (tmp_path / "attempts_single_heuristic_floating_adjust_local_head.csv").is_file()
