"""`grasplab train`: fit, leave-one-scene-out table, model selection, saving, clear errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.commands.train import train
from core.ranking import load_model
from core.ranking.errors import RankingDataError
from core.ranking.synthetic import SyntheticRankingConfig, make_ranking_data

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def write_npz(path: Path, **overrides: object) -> Path:
    data = make_ranking_data(
        SyntheticRankingConfig(n_groups=4, n_candidates=40, n_features=6, label_noise=0.0), seed=3
    )
    arrays = {
        "X": data.X,
        "y": data.y,
        "groups": data.groups,
        "keys": np.array([f"edge:{i}" for i in range(len(data.y))]),
        "feature_names": np.array(data.feature_names),
    }
    arrays.update(overrides)
    arrays = {name: value for name, value in arrays.items() if value is not None}
    np.savez(path, **arrays)
    return path


def test_cv_table_selects_and_saves_the_best(tmp_path, capsys):
    data = write_npz(tmp_path / "train.npz")
    out = tmp_path / "model.json"
    assert train(data, ranker="all", C=(1.0, 10.0), cv="loso", out=out, json_output=True) == 0
    result = json.loads(capsys.readouterr().out)
    rows = {row["ranker"]: row for row in result["cv"]}
    assert set(rows) >= {"ndcg C=1", "ndcg C=10", "pairwise C=1", "pointwise C=10"}
    assert all(row["n_folds"] == 4 for row in rows.values())
    best = max(rows.values(), key=lambda row: (row["ndcg_mean"], row["top1_precision"]))
    assert result["selected"] == best["ranker"]
    model = load_model(out, feature_names=[f"feature_{i:02d}" for i in range(6)])
    assert model.C == float(best["ranker"].split("C=")[1])


def test_fit_one_ranker_prints_a_summary(tmp_path, capsys):
    data = write_npz(tmp_path / "train.npz")
    assert train(data, ranker="pairwise", out=tmp_path / "m.json") == 0
    assert "pairwise: training NDCG@10" in capsys.readouterr().out
    assert load_model(tmp_path / "m.json").training_summary_["n_groups"] == 4


def test_without_cv_the_table_is_a_training_fit_and_says_so(tmp_path, capsys):
    assert train(write_npz(tmp_path / "t.npz"), ranker="all", cv="none", json_output=True) == 0
    result = json.loads(capsys.readouterr().out)
    assert not result["cross_validated"] and result["best"] is None
    assert result["note"].startswith("training fit only (--cv none")
    assert {row["n_folds"] for row in result["rows"]} == {0}
    assert result["chosen"] == "ndcg"  # the seed's ranker when nothing is held out


def test_save_picks_the_ranker_and_a_wrong_name_is_refused(tmp_path, capsys):
    data = write_npz(tmp_path / "t.npz")
    out = tmp_path / "m.json"
    assert train(data, ranker="all", save="pointwise", out=out) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith("leave-one-scene-out over 4 scenes")
    assert "saving pointwise (picked with --save; the best held-out is" in text
    assert type(load_model(out)).__name__ == "PointwiseRanker"
    with pytest.raises(ValueError, match=r"save: expected one of the compared rankers \['ndcg', 'pairwise', 'pointwise'\], got 'svm'"):
        train(data, save="svm")


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"keys": None}, "keys: missing"),
        ({"feature_names": np.array(["a", "b"])}, "feature_names: expected 6 names"),
        ({"y": np.full(160, 3)}, "y: label 3 at row 0"),
    ],
)
def test_bad_training_file_names_file_and_field(tmp_path, overrides, field):
    path = write_npz(tmp_path / "bad.npz", **overrides)
    with pytest.raises(RankingDataError, match=f"bad.npz: {field}"):
        train(path)


def test_cli_end_to_end_and_error_exit(tmp_path):
    data = write_npz(tmp_path / "train.npz")
    ok = subprocess.run(
        [
            *GRASPLAB,
            "train",
            str(data),
            "--ranker",
            "pointwise",
            "--cv",
            "loso",
            "--out",
            str(tmp_path / "m.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert ok.returncode == 0, ok.stderr
    assert "NDCG@10 (mean ± std)" in ok.stdout and "pointwise" in ok.stdout
    assert (tmp_path / "m.json").is_file()
    bad = subprocess.run(
        [*GRASPLAB, "train", str(tmp_path / "missing.sqlite")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
    assert "missing.sqlite: no label store here; create one with `grasplab label SCENE" in bad.stderr


@pytest.fixture(scope="module")
def labeled_store(tmp_path_factory) -> Path:
    """A store with segmentation-rule labels on three shipped scenes (~200 candidates each)."""
    from core.planners.edge_pairs import PlannerConfig, plan
    from core.scene_io import load_any, scene_identity
    from labeling.rules import segmentation_labels
    from labeling.store import LabelStore

    db = tmp_path_factory.mktemp("store") / "labels.sqlite"
    with LabelStore(db) as store:
        for name in ("single_000", "single_001", "single_002"):
            scene = load_any(name)
            grasps = plan(scene, seed=0)
            rng = np.random.default_rng(0)  # the top 100 and 100 at random: every scene has two labels
            picked = np.unique(np.concatenate([grasps.order()[:100], rng.choice(len(grasps), 100, replace=False)]))
            store.register_identity(scene_identity(scene))
            store.add_candidates(name, grasps.planner, grasps)
            labels = segmentation_labels(scene, grasps, PlannerConfig().gripper)[picked]
            store.label_many(name, dict(zip(grasps.keys[picked].tolist(), labels.tolist())), "rule", "human")
    return db


def _table_without_times(rows) -> list[tuple]:
    return [(r["ranker"], r["ndcg_mean"], r["ndcg_std"], r["top1_precision"], r["n_folds"], r["n_scored"]) for r in rows]


def test_the_routine_and_the_cli_give_one_table_for_one_store(labeled_store: Path, tmp_path: Path) -> None:
    from labeling.store import LabelStore
    from labeling.train import train_from_store

    with LabelStore(labeled_store, create=False) as store:
        routine = train_from_store(store, out=tmp_path / "routine.json")
    assert routine.cross_validated and routine.n_scenes == 3
    assert routine.selected == routine.report.best
    cli = subprocess.run(
        [*GRASPLAB, "train", str(labeled_store), "--out", str(tmp_path / "cli.json"), "--json-output"],
        capture_output=True, text=True, timeout=600,
    )
    assert cli.returncode == 0, cli.stderr
    result = json.loads(cli.stdout)
    assert _table_without_times(result["rows"]) == _table_without_times([r.as_dict() for r in routine.rows])
    assert (result["chosen"], result["best"], result["note"]) == (routine.selected, routine.report.best, routine.report.note)
    saved = [json.loads((tmp_path / f"{which}.json").read_text()) for which in ("cli", "routine")]
    by_cli, by_routine = ((m["ranker"], m["C"], m.get("weights")) for m in saved)
    assert by_cli == by_routine


def test_the_train_button_reports_the_same_table_and_saves_the_pick(labeled_store: Path, tmp_path: Path) -> None:
    """app.services.train (the Train button) and train_from_store (`grasplab train`) share select_ranker."""
    import shutil

    from app.config import ServeConfig
    from app.markup import md_text
    from app.panels.labeling import train_markdown
    from app.records import TRAIN_SAVE_OPTIONS, TrainReport
    from app.services import Services
    from core.ranking.selection import ALL_RANKERS
    from labeling.store import LabelStore
    from labeling.train import train_from_store

    db = tmp_path / "labels.sqlite"
    shutil.copy(labeled_store, db)
    with LabelStore(db, create=False) as store:
        routine = train_from_store(store, out=tmp_path / "routine.json")
    services = Services(ServeConfig(scene="single_000", db=db))
    try:
        default = services.train()
        picked = services.train(save="pointwise")
    finally:
        services.close()
    assert isinstance(default, TrainReport) and default.cross_validated and default.n_scenes == 3
    assert TRAIN_SAVE_OPTIONS[1:] == ALL_RANKERS  # the Save dropdown offers every ranker the routine knows
    expected = [(r.ranker, r.ndcg_mean, r.ndcg_std, r.top1_precision) for r in routine.rows]
    for report in (default, picked):
        assert [(r.ranker, r.ndcg_mean, r.ndcg_std, r.top1_precision) for r in report.rows] == expected
        assert (report.note, report.best) == (routine.report.note, routine.report.best)
    assert (default.selected, default.picked) == (routine.report.best, False)
    assert (picked.selected, picked.picked) == ("pointwise", True)
    assert type(load_model(db.with_suffix(".model.json"))).__name__ == "PointwiseRanker"
    text = train_markdown(picked)
    assert "saved **pointwise** (your pick; the best held-out is" in text
    assert text.count("★") == 1 and md_text(routine.report.note) in text


def test_with_two_scenes_the_button_says_it_reports_training_fit(labeled_store: Path, tmp_path: Path) -> None:
    import shutil

    from app.config import ServeConfig
    from app.panels.labeling import train_markdown
    from app.services import Services
    from labeling.store import LabelStore

    db = tmp_path / "labels.sqlite"
    shutil.copy(labeled_store, db)
    with LabelStore(db, create=False) as store:
        for key in store.current_labels("single_002"):
            store.clear("single_002", key, "rule", "human")
    services = Services(ServeConfig(scene="single_000", db=db))
    try:
        report = services.train()
    finally:
        services.close()
    assert not report.cross_validated and report.best is None and report.n_scenes == 2
    assert report.selected == "ndcg" and not report.picked
    assert report.note.startswith("training fit only (fewer than 3 labeled scenes; 2 scenes)")
    text = train_markdown(report)
    assert "on the training labels (fewer than 3 scenes)" in text and "no held-out figures" in text


def test_an_npz_scene_labeled_through_services_trains(tmp_path: Path) -> None:
    """The scene's identity (scene.json name) is its store name, whatever file it was opened by."""
    from app.config import ServeConfig
    from app.services import Services
    from core.planners.edge_pairs import PlannerConfig
    from core.scene_io import load_any, save_npz
    from labeling.rules import segmentation_labels
    from labeling.store import LabelStore
    from labeling.train import train_from_store

    npz = save_npz(load_any("single_003"), tmp_path / "renamed.npz")
    db = tmp_path / "labels.sqlite"
    services = Services(ServeConfig(scene=str(npz), db=db))
    try:
        catalogue_names = [str(npz), "single_000", "single_001"]
        for name in catalogue_names:
            grasps = services.plan(name, 300, 0)
            store_name = services.ensure_registered(name, grasps)
            labels = segmentation_labels(services.catalog.load(name), grasps, PlannerConfig().gripper)
            services.store.label_many(store_name, dict(zip(grasps.keys.tolist(), labels.tolist())), "rule", "human")
        assert services.store_name(str(npz)) == "single_003"
        assert services.catalog.from_store_name("single_003") == "single_003"  # the shipped twin is offered too
        assert len(services.label_records(str(npz))) == 300
    finally:
        services.close()
    with LabelStore(db, create=False) as store:
        assert {s.name for s in store.scenes()} == {"single_003", "single_000", "single_001"}
        result = train_from_store(store, out=tmp_path / "m.json")
    assert result.n_scenes == 3 and result.cross_validated
