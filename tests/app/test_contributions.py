"""The inspector's score breakdown (issue 13 §4): contributions sum to the score the ranker gave,
for the heuristic's terms and for a fitted linear ranker; the top lists are ordered; the typed
number boxes' checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.contributions import breakdown_of, heuristic_breakdown, linear_breakdown
from app.validate import Rejected, typed_number
from core.features.heuristic import heuristic_score
from core.planners.edge_pairs import PlannerConfig, plan
from core.ranking import PairwiseRankSVM
from core.scene_io import load_any


@pytest.fixture(scope="module")
def grasps():
    config = PlannerConfig()
    config = dataclasses.replace(config, candidates=dataclasses.replace(config.candidates, sample_size=150))
    return plan(load_any("single_000"), config, seed=0)


def test_heuristic_terms_sum_to_the_heuristic_score(grasps) -> None:
    scores = heuristic_score(grasps.features, grasps.feature_names)
    for index in range(0, len(grasps), 17):
        breakdown = heuristic_breakdown(grasps.features[index], grasps.feature_names)
        assert breakdown.kind == "heuristic" and len(breakdown.terms) == 6
        assert sum(t.contribution for t in breakdown.terms) == pytest.approx(scores[index], abs=1e-5)
        assert all(t.contribution <= 0 for t in breakdown.terms)  # penalties only lower it


def test_linear_contributions_sum_to_the_decision_function(grasps) -> None:
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 3, len(grasps))
    groups = np.arange(len(grasps)) // 30
    model = PairwiseRankSVM().fit(grasps.features, labels, groups, feature_names=grasps.feature_names)
    scores = model.decision_function(grasps.features)
    for index in (0, 5, len(grasps) - 1):
        breakdown = breakdown_of("m.json", model, grasps.features[index], grasps.feature_names)
        assert breakdown is not None and breakdown.kind == "linear"
        assert breakdown.score == pytest.approx(scores[index], rel=1e-9, abs=1e-9)
        # Each contribution by hand: weight × standardised value.
        f = 3
        expected = model.coef_[f] * (grasps.features[index, f] - model.scaler_mean_[f]) / model.scaler_scale_[f]
        assert breakdown.terms[f].contribution == pytest.approx(expected)


def test_top_lists_are_the_largest_each_way() -> None:
    names = [f"f{i}" for i in range(8)]
    breakdown = linear_breakdown("m", np.array([1, -2, 3, -4, 5, -6, 0.5, -0.5]), np.zeros(8), np.ones(8), np.ones(8), names)
    ups, downs = breakdown.top(2)
    assert [t.name for t in ups] == ["f4", "f2"] and [t.name for t in downs] == ["f5", "f3"]
    assert breakdown.score == pytest.approx(-3.0)
    text = breakdown.text(2)
    assert "raises it" in text and "f4" in text and "f5" in text and "f0" not in text
    assert breakdown_of("m", object(), np.ones(8), names) is None  # a model without weights


@pytest.mark.parametrize(
    ("typed", "expected"), [("1e3", 1000), (" 10,000 ", 10_000), ("2500", 2500), (400, 400), (5000.0, 5000)]
)
def test_typed_numbers_are_read(typed, expected) -> None:
    assert typed_number(typed, 10, 200_000, "Sample size", kept=10_000) == expected


@pytest.mark.parametrize(
    ("typed", "words"),
    [
        ("abc", "is not a number; nothing changed"), ("", "empty"), ("-5", "outside the allowed range 10..200,000; kept 10,000"),
        ("99999999999", "outside the allowed range"), ("12.5", "not a whole number"), ("nan", "not a finite number"),
        (True, "expected a number"), ([1], "expected a number"),
    ],
)
def test_bad_typed_numbers_say_what_happened(typed, words) -> None:
    with pytest.raises(Rejected, match="Sample size") as info:
        typed_number(typed, 10, 200_000, "Sample size", kept=10_000)
    assert words in str(info.value)


def test_typed_fractions() -> None:
    assert typed_number("0.05", 0.0, 0.1, "Range min", whole=False) == pytest.approx(0.05)
    with pytest.raises(Rejected, match=r"outside the allowed range 0\.\.0\.1; nothing changed"):
        typed_number("0.5", 0.0, 0.1, "Range min", whole=False)


def test_plan_explain_prints_the_inspectors_contributions(grasps) -> None:
    import subprocess
    import sys

    key = str(grasps.keys[grasps.order()[0]])
    result = subprocess.run(
        [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()", "plan", "single_000", "--sample", "150",
         "--model", "heuristic", "--explain", key],
        capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    index = grasps.index_of(key)
    expected = heuristic_breakdown(grasps.features[index], grasps.feature_names).text()
    assert expected in result.stdout  # the same breakdown the browser's inspector draws as bars
    assert "raises it" in result.stdout and "lowers it" in result.stdout
