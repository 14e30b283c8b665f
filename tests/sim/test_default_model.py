"""The default-model pipeline: candidate selection, seeds, a tiny end-to-end run, the shipped file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.grasps import GraspSet, Prefilter
from core.ranking.default import DEFAULT_MODEL_FILE as DEFAULT_MODEL
from sim.default_model import (
    TRAIN_FIRST_INDEX,
    TRAIN_SEED,
    DefaultModelConfig,
    build_default_model,
    hard_picks,
    scene_name,
    select_candidates,
)

REPO = Path(__file__).resolve().parents[2]


def _grasps(scores: list[float], prefilter: list[int]) -> GraspSet:
    n = len(scores)
    return GraspSet(
        planner="edge_pairs", kind="two_finger", keys=np.array([f"k{i:02d}" for i in range(n)]),
        T_world_grasp=np.tile(np.eye(4), (n, 1, 1)), width=np.full(n, 0.03),
        contacts_world=np.zeros((n, 2, 3)), contacts_px=np.zeros((n, 2, 2), dtype=np.int32),
        features=np.zeros((n, 1), dtype=np.float32), feature_names=("f",), quality=np.zeros(n),
        scores=np.array(scores, dtype=np.float64), prefilter=np.array(prefilter, dtype=np.int8),
    )


def test_selection_is_the_best_ok_ones_then_a_seeded_sample_of_the_other_ok_ones() -> None:
    rng = np.random.default_rng(3)
    scores = rng.permutation(40).astype(float).tolist()
    prefilter = [int(Prefilter.OK) if i % 3 else 1 for i in range(40)]  # every third one rejected
    grasps = _grasps(scores, prefilter)
    chosen = select_candidates(grasps, top_n=5, random_n=6, seed=1, index=2)
    ok = [i for i in range(40) if prefilter[i] == Prefilter.OK]
    best = sorted(ok, key=lambda i: -scores[i])[:5]  # brute-force oracle, no ties
    assert chosen[:5] == best
    drawn = chosen[5:]
    assert len(drawn) == 6 and len(set(chosen)) == 11
    assert all(prefilter[i] == Prefilter.OK and i not in best for i in drawn)
    assert chosen == select_candidates(grasps, 5, 6, seed=1, index=2)  # seeded
    assert chosen != select_candidates(grasps, 5, 6, seed=1, index=3)  # each scene its own draw
    # Fewer OK candidates than asked for: all of them, once.
    assert sorted(select_candidates(grasps, 20, 20, seed=1, index=2)) == ok


def test_hard_picks_are_the_models_best_unlabeled_then_one_per_stratum() -> None:
    rng = np.random.default_rng(5)
    n = 60
    model_scores = rng.normal(size=n)
    prefilter = [int(Prefilter.OK) if i % 4 else int(Prefilter.COLLIDING) for i in range(n)]
    grasps = _grasps(rng.normal(size=n).tolist(), prefilter)
    ok_by_model = sorted((i for i in range(n) if prefilter[i] == Prefilter.OK), key=lambda i: -model_scores[i])
    labeled = {f"k{i:02d}" for i in ok_by_model[:3:2]}  # the model's 1st and 3rd are labeled already
    picks = hard_picks(grasps, model_scores, labeled, top_n=4, spread_n=3, seed=1, index=9, round_=2)
    unlabeled = [i for i in ok_by_model if f"k{i:02d}" not in labeled]  # brute-force oracle
    assert picks[:4] == unlabeled[:4]
    rest = unlabeled[4:]
    strata = np.array_split(np.arange(len(rest)), 3)
    assert len(picks) == 7 and len(set(picks)) == 7
    for pick, stratum in zip(picks[4:], strata):
        assert rest.index(pick) in stratum  # one from each stratum, best stratum first
    assert all(prefilter[i] == Prefilter.OK for i in picks)
    assert picks == hard_picks(grasps, model_scores, labeled, 4, 3, seed=1, index=9, round_=2)  # seeded
    assert picks[4:] != hard_picks(grasps, model_scores, labeled, 4, 3, seed=1, index=9, round_=3)[4:]


def test_config_checks_its_fields_and_plans_disjoint_training_scenes() -> None:
    with pytest.raises(ValueError, match="scenes_per_kind"):
        DefaultModelConfig(scenes_per_kind=(1, 1))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="top_n"):
        DefaultModelConfig(top_n=1, random_n=0)
    with pytest.raises(ValueError, match="trials"):
        DefaultModelConfig(trials=0)
    with pytest.raises(ValueError, match=r"DefaultModelConfig\.C"):
        DefaultModelConfig(C=(10.0, -1.0))
    with pytest.raises(ValueError, match="feature_sets"):
        DefaultModelConfig(feature_sets=("thesis", "colour"))
    with pytest.raises(ValueError, match="cv_folds"):
        DefaultModelConfig(scenes_per_kind=(1, 1, 1), cv_folds=5)
    config = DefaultModelConfig()
    assert config.rounds >= 3  # issue 11: at least three hard-example rounds
    plan = config.scene_plan()
    assert len(plan) == sum(config.scenes_per_kind) >= 60
    assert {kind for kind, _ in plan} == {"single", "packed", "pile"}
    indices = [index for _, index in plan]
    assert len(set(indices)) == len(indices) and min(indices) == TRAIN_FIRST_INDEX
    assert config.seed == TRAIN_SEED != 0  # eval and the shipped scenes use seed 0
    assert scene_name("pile", 10040) == "train_pile_10040"


def test_tiny_pipeline_labels_its_own_top_picks_and_writes_a_model(tmp_path: Path) -> None:
    from core.ranking import NDCGRankSVM, load_model
    from labeling.store import LabelStore

    config = DefaultModelConfig(
        scenes_per_kind=(1, 1, 1), top_n=4, random_n=4, rounds=1, picks_top_n=2, picks_spread_n=1, trials=2,
        workers=1, C=(10.0,), cv_folds=3, build_dir=tmp_path / "build", model_path=tmp_path / "model.json",
    )
    summary = build_default_model(config)
    model = load_model(config.model_path)
    assert isinstance(model, NDCGRankSVM)
    rounds = summary["rounds"]
    assert [r["round"] for r in rounds] == [0, 1, 2]  # seed, one hard round, the final fit
    assert rounds[1]["labels"] > rounds[0]["labels"]  # the hard round labeled new picks
    assert model.training_summary_["n_samples"] == rounds[2]["labels_before_fit"]
    with LabelStore(config.build_dir / "labels.sqlite", create=False) as store:
        stored = sum(len(store.current_labels(row["scene"])) for row in summary["scenes"] if "labels" in row)
    assert stored == summary["n_labels"] == rounds[-1]["labels"]
    assert sum(summary["reasons"].values()) == config.trials * summary["n_labels"]
    assert json.loads(config.model_path.read_text())["feature_set"] == summary["feature_set"]
    card = config.model_path.with_suffix(".md").read_text()
    assert f"seed {TRAIN_SEED}" in card and "| all |" in card and "## Rounds" in card
    assert all(0.0 <= r["top1_success"]["all"] <= 1.0 for r in rounds)


def test_the_shipped_default_is_never_worse_than_the_heuristic() -> None:
    """The guard of issue 11 §3: ``plan``/``serve``/``eval`` use the model only if its
    recorded held-out eval is not below the heuristic's on any kind, and the recorded
    figures are the ones in ``docs/eval``'s summaries."""
    from core.planners.edge_pairs import PlannerConfig
    from core.ranking import load_model
    from core.ranking.default import DEFAULT_MANIFEST, default_ranker
    from sim.evaluate import KINDS

    shipped = default_ranker()
    assert DEFAULT_MODEL.is_file() and DEFAULT_MODEL.with_suffix(".md").is_file()
    model = load_model(DEFAULT_MODEL)
    planner_columns = {info.name for info in PlannerConfig().registry()}
    assert set(model.feature_names_in_) <= planner_columns  # it scores today's plans by name
    assert json.loads(DEFAULT_MODEL.read_text())["feature_set"] in ("thesis", "thesis+clearance")
    if not DEFAULT_MANIFEST.is_file():
        assert shipped.ranker == "heuristic" and shipped.model_path is None
        return
    manifest = json.loads(DEFAULT_MANIFEST.read_text())
    if shipped.ranker == "model":
        assert set(shipped.eval) == set(KINDS)
        for kind, rates in shipped.eval.items():
            assert rates["model"] >= rates["heuristic"], kind
    else:
        assert shipped.model_path is None
    eval_dir = REPO / "docs" / "eval"
    stem = Path(manifest["model"]).stem
    for kind, rates in shipped.eval.items():
        for name, label in (("heuristic", "heuristic"), ("model", stem)):
            summary = json.loads((eval_dir / f"summary_{kind}_{label}_{manifest['mode']}.json").read_text())
            assert summary["rounds"] == manifest["rounds"]
            assert summary["success_rate"] == pytest.approx(rates[name])
