"""``grasplab eval --planner cnn`` (issue 16 §3): the CNN's top-1 in VGN's clutter-removal eval, on
the two-finger hand and, with ``--hand three_finger``, on the three-finger hand; seeded."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from sim.evaluate import NOT_ATTEMPTS, EvalConfig, evaluate
from sim.execute import REASONS

GRASPLAB = str(Path(sys.executable).with_name("grasplab"))
# seed 1: the CNN's training scenes are seed 0's (docs/cnn/data_card.md)
SMALL: dict[str, Any] = dict(kind="single", rounds=2, seed=1, planner="cnn", mode="floating", max_attempts=3,
                             settle_steps=60)


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, tuple[dict[str, Any], Path]]:
    """The small CNN run on each hand (None: the planner's own kind, two fingers), each in its folder."""
    out = {}
    for hand in (None, "two_finger", "three_finger"):
        folder = tmp_path_factory.mktemp(f"eval_cnn_{hand}")
        out[str(hand)] = evaluate(EvalConfig(**SMALL, hand=hand), folder), folder
    return out


@pytest.mark.parametrize("hand", ["two_finger", "three_finger"])
def test_cnn_eval_counts_attempts_with_known_reasons(runs, hand: str) -> None:
    summary, folder = runs[hand]
    rows = _rows(folder / f"attempts_single_heuristic_floating_cnn_{hand}.csv")
    executed = [r for r in rows if r["reason"] not in NOT_ATTEMPTS]
    assert summary["rounds"] == 2 and summary["objects_placed"] == 2
    assert summary["attempts"] == len(executed) >= 2  # a single object: at least one grasp per round
    assert {r["reason"] for r in rows} <= set(REASONS) | set(NOT_ATTEMPTS)
    assert all(r["key"].startswith("cnn:") for r in executed)
    assert summary["successes"] == sum(r["success"] == "True" for r in executed)
    assert summary["success_rate"] == pytest.approx(summary["successes"] / summary["attempts"], abs=1e-6)
    assert sum(summary["reasons"].values()) == len(rows)
    assert summary["config"]["hand"] == hand and summary["config"]["planner"] == "cnn"


def test_the_cnn_runs_on_its_own_kind_by_default_and_the_same_seed_gives_the_same_run(runs, tmp_path) -> None:
    own, _ = runs["None"]
    two, _ = runs["two_finger"]
    assert {k: v for k, v in own.items() if k != "config"} == {k: v for k, v in two.items() if k != "config"}
    again = evaluate(EvalConfig(**SMALL, hand="three_finger"), tmp_path)
    assert again == runs["three_finger"][0]


def test_an_unknown_hand_is_refused() -> None:
    with pytest.raises(ValueError, match=r"EvalConfig\.hand"):
        EvalConfig(hand="suction")


def test_the_eval_command_takes_the_cnn_and_a_hand(tmp_path) -> None:
    run = subprocess.run(
        [GRASPLAB, "eval", "--planner", "cnn", "--hand", "three_finger", "--kind", "single", "--rounds", "1",
         "--seed", "1", "--mode", "floating", "--max-attempts", "2", "--out", str(tmp_path)],
        capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)  # stdout is the summary JSON only
    assert summary["config"]["planner"] == "cnn" and summary["config"]["hand"] == "three_finger"
    assert (tmp_path / "summary_single_heuristic_floating_cnn_three_finger.json").is_file()
