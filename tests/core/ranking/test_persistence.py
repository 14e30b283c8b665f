"""save_model / load_model: identical scores after a round trip, clear errors on mismatch or bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import GraspLabError
from core.ranking.errors import ModelFeatureMismatchError, ModelFormatError
from core.ranking.heuristic import HeuristicRanker
from core.ranking.ndcg_svm import NDCGRankSVM
from core.ranking.pairwise import PairwiseRankSVM
from core.ranking.persistence import MODEL_FORMAT, library_version, load_model, save_model
from core.ranking.pointwise import PointwiseRanker


@pytest.mark.parametrize(
    "ranker",
    [NDCGRankSVM(C=5.0, k=7), PairwiseRankSVM(), PointwiseRanker(class_weight="balanced")],
    ids=["ndcg_svm", "pairwise", "pointwise"],
)
def test_round_trip_gives_identical_scores(tmp_path, small_data, ranker):
    names = small_data.feature_names
    model = ranker.fit(small_data.X, small_data.y, small_data.groups, feature_names=names)
    path = save_model(model, tmp_path / "sub" / "model.json")
    loaded = load_model(path, feature_names=names)
    assert type(loaded) is type(model)
    assert loaded.get_params() == model.get_params()
    np.testing.assert_array_equal(
        loaded.decision_function(small_data.X), model.decision_function(small_data.X)
    )
    document = json.loads(path.read_text())
    assert document["format"] == MODEL_FORMAT
    assert document["feature_names"] == list(names)
    assert document["k"] == model.k and document["C"] == model.C
    assert document["library_version"] == library_version()
    summary = document["training_summary"]
    assert summary["n_groups"] == 8 and summary["n_samples"] == len(small_data.y)
    assert set(summary["label_counts"]) == {"0", "1", "2"}


def test_heuristic_round_trip(tmp_path):
    from core.features.heuristic import REQUIRED_NAMES

    rng = np.random.default_rng(0)
    names = list(REQUIRED_NAMES)
    X = np.abs(rng.normal(size=(20, len(names)))) * 0.01
    model = HeuristicRanker(feature_names=names).fit(X, rng.integers(0, 3, 20), [0] * 10 + [1] * 10)
    loaded = load_model(save_model(model, tmp_path / "h.json"), feature_names=names)
    np.testing.assert_array_equal(loaded.decision_function(X), model.decision_function(X))


def test_a_missing_feature_is_named_and_columns_are_taken_by_name(tmp_path, small_data):
    names = list(small_data.feature_names)
    model = NDCGRankSVM().fit(small_data.X, small_data.y, small_data.groups, feature_names=names)
    path = save_model(model, tmp_path / "model.json")
    # Another order and extra columns are fine: the model's columns are taken by name.
    order = np.array([3, 0, 7, 1, 6, 2, 5, 4])
    extra = np.random.default_rng(0).normal(size=(len(small_data.y), 2))
    shuffled_names = [names[k] for k in order] + ["extra_a", "extra_b"]
    shuffled = np.concatenate([small_data.X[:, order], extra], axis=1)
    loaded = load_model(path, feature_names=shuffled_names)
    np.testing.assert_allclose(loaded.score_named(shuffled, shuffled_names), model.decision_function(small_data.X),
                               rtol=1e-12, atol=1e-12)
    # A missing column is named, with the file.
    with pytest.raises(ModelFeatureMismatchError, match="lacks") as info:
        load_model(path, feature_names=names[:7])
    assert isinstance(info.value, GraspLabError) and isinstance(info.value, ValueError)
    assert repr(names[7]) in str(info.value) and str(path) in str(info.value)
    assert info.value.missing == (names[7],)


def _thesis_plan(n: int, names: tuple[str, ...], seed: int):
    from core.grasps import GraspSet

    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    return GraspSet(
        planner="edge_pairs", kind="two_finger",
        keys=np.array([f"edge:{k},0:{k + 1},0" for k in range(n)]), T_world_grasp=T,
        width=np.full(n, 0.05), contacts_world=np.zeros((n, 2, 3)), contacts_px=np.zeros((n, 2, 2), np.int32),
        features=rng.normal(size=(n, len(names))).astype(np.float32), feature_names=names,
        quality=np.zeros(n), scores=np.zeros(n), prefilter=np.zeros(n, np.int8),
    )


def test_feature_sets_are_recorded_and_a_thesis_model_scores_a_plan_with_clearance_columns(tmp_path):
    import json

    from core.features import FEATURE_NAMES, FEATURE_SETS, feature_columns
    from core.ranking import fit_feature_set, score_grasps

    everything = FEATURE_SETS["thesis+clearance"]
    plan = _thesis_plan(120, everything, seed=3)
    rng = np.random.default_rng(4)
    y, groups = rng.integers(0, 3, 120), np.repeat(np.arange(4), 30)
    for feature_set in ("thesis", "thesis+clearance"):
        model = fit_feature_set(NDCGRankSVM(C=1.0), plan.features, y, groups, plan.feature_names, feature_set)
        path = save_model(model, tmp_path / f"{feature_set}.json")
        document = json.loads(path.read_text())
        assert document["feature_set"] == feature_set and tuple(document["feature_names"]) == FEATURE_SETS[feature_set]
        loaded = load_model(path, feature_names=plan.feature_names)
        assert loaded.feature_set_ == feature_set
        columns = feature_columns(plan.feature_names, feature_set)
        expected = model.decision_function(plan.features[:, columns].astype(np.float64))
        np.testing.assert_allclose(score_grasps(loaded, plan), expected, rtol=1e-12, atol=1e-12)
    # The thesis model scores a 42-column plan too; the clearance model refuses one, naming a column.
    thesis_only = _thesis_plan(10, FEATURE_NAMES, seed=5)
    assert score_grasps(load_model(tmp_path / "thesis.json"), thesis_only).shape == (10,)
    with pytest.raises(ModelFeatureMismatchError, match="clearance_finger_c1"):
        score_grasps(load_model(tmp_path / "thesis+clearance.json"), thesis_only)


def test_an_old_model_file_without_feature_set_loads_as_thesis(tmp_path):
    import json

    from core.features import FEATURE_NAMES

    plan = _thesis_plan(60, FEATURE_NAMES, seed=6)
    rng = np.random.default_rng(7)
    model = NDCGRankSVM(C=1.0).fit(plan.features, rng.integers(0, 3, 60), np.repeat(np.arange(3), 20),
                                   feature_names=list(FEATURE_NAMES))
    path = save_model(model, tmp_path / "old.json")
    document = json.loads(path.read_text())
    del document["feature_set"]
    path.write_text(json.dumps(document))
    assert load_model(path).feature_set_ == "thesis"
    # A recorded set must be known and match the names.
    for bad, field in (({"feature_set": "everything"}, "feature_set"),
                       ({"feature_set": "thesis+clearance"}, "feature_names")):
        path.write_text(json.dumps({**document, **bad}))
        with pytest.raises(ModelFormatError, match=field):
            load_model(path)


def test_feature_columns_selects_by_name_and_names_a_missing_column():
    from core.features import CLEARANCE_NAMES, FEATURE_NAMES, FEATURE_SETS, feature_columns

    assert len(FEATURE_SETS["thesis"]) == 42 and FEATURE_SETS["thesis"] == FEATURE_NAMES
    assert FEATURE_SETS["thesis+clearance"] == FEATURE_NAMES + CLEARANCE_NAMES
    names = list(reversed(FEATURE_SETS["thesis+clearance"]))
    columns = feature_columns(names, "thesis")
    assert [names[k] for k in columns] == list(FEATURE_NAMES)
    with pytest.raises(ValueError, match=r"'thesis\+clearance'.*missing.*clearance_finger_c1"):
        feature_columns(FEATURE_NAMES, "thesis+clearance")
    with pytest.raises(ValueError, match="feature_set"):
        feature_columns(FEATURE_NAMES, "nonsense")


def test_save_needs_feature_names(tmp_path, small_data):
    model = PointwiseRanker().fit(small_data.X, small_data.y, small_data.groups)
    with pytest.raises(ValueError, match="without feature names"):
        save_model(model, tmp_path / "m.json")
    path = save_model(model, tmp_path / "m.json", feature_names=small_data.feature_names)
    assert load_model(path).feature_names_in_.tolist() == list(small_data.feature_names)
    with pytest.raises(ValueError, match="not fitted"):
        save_model(PointwiseRanker(), tmp_path / "n.json", feature_names=["a"])


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda d: d.update(format="other/1"), "format"),
        (lambda d: d.update(ranker="forest"), "ranker"),
        (lambda d: d["weights"].pop(), "weights"),
        (lambda d: d["scaler"].update(scale=[0.0] * len(d["scaler"]["scale"])), "scaler.scale"),
        (lambda d: d.pop("feature_names"), "feature_names"),
        (lambda d: d["params"].update(depth=3), "params"),
    ],
)
def test_bad_model_file_names_the_field(tmp_path, small_data, edit, field):
    model = PairwiseRankSVM().fit(
        small_data.X, small_data.y, small_data.groups, feature_names=small_data.feature_names
    )
    path = save_model(model, tmp_path / "m.json")
    document = json.loads(path.read_text())
    edit(document)
    path.write_text(json.dumps(document))
    with pytest.raises(ModelFormatError, match=f"m.json: {field}"):
        load_model(path)


def test_unreadable_model_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(ModelFormatError, match=r"broken\.json: <json>"):
        load_model(path)
    with pytest.raises(FileNotFoundError, match=r"missing\.json"):
        load_model(tmp_path / "missing.json")
