"""sim.cnn_eval: the same scene and perturbation for every planner, on both hands; seeded."""

from __future__ import annotations

import pytest

from sim.cnn_eval import CnnSimConfig, compare_in_sim

CONFIG = CnnSimConfig(kind="single", rounds=1, seed=1, planners=("cnn", "centre_point"))


def test_rows_per_planner_and_hand_and_seeded():
    a = compare_in_sim(CONFIG, progress=False)
    b = compare_in_sim(CONFIG, progress=False)
    assert a == b
    assert [(r["planner"], r["hand"]) for r in a["rows"]] == [
        ("cnn", "two_finger"), ("cnn", "three_finger"), ("centre_point", "two_finger"), ("centre_point", "three_finger"),
    ]
    assert len({r["scene"] for r in a["rows"]}) == 1
    for row in a["rows"]:
        assert row["success"] == (row["reason"] == "success")
    assert a["rows"][0]["key"].startswith("cnn:")
    cnn = a["success"]["cnn"]["two_finger"]
    assert cnn["rounds"] == 1 and cnn["successes"] in (0, 1)


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match=r"CnnSimConfig\.hands"):
        CnnSimConfig(hands=("suction",))
    with pytest.raises(ValueError, match=r"CnnSimConfig\.rounds"):
        CnnSimConfig(rounds=0)
