"""Training sets: features recomputed from scene folders for the stored keys, on real planner output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import run
from core.grasps import GraspSet
from core.planners.edge_pairs import plan
from core.scene_io import load_scene, save_npz, save_scene, scene_content_hash
from labeling.errors import LabelValueError
from labeling.export import export_training, export_training_arrays
from labeling.store import LabelStore
from labeling.training_set import find_scene_dir, find_scene_source
from tests.utils import box_scene

BOX_SIZES = {"box_a": 0.05, "box_b": 0.04}  # m
N_LABELED = {"box_a": 8, "box_b": 5}


@pytest.fixture
def labeled(tmp_path: Path) -> tuple[Path, Path, dict[str, GraspSet], dict[str, dict[str, tuple[int, str]]]]:
    """Two planned scene folders, their candidates in a store, and some labels of each source."""
    root = tmp_path / "scenes"
    db = tmp_path / "labels.sqlite"
    planned: dict[str, GraspSet] = {}
    expected: dict[str, dict[str, tuple[int, str]]] = {}
    rng = np.random.default_rng(11)
    with LabelStore(db) as store:
        for name, size in BOX_SIZES.items():
            folder = save_scene(box_scene(box_size=size, name=name), root / name)
            grasps = plan(load_scene(folder), seed=0)
            planned[name] = grasps
            store.register_scene(name, scene_content_hash(folder))
            store.add_candidates(name, grasps.planner, grasps)
            picks = rng.choice(len(grasps), size=N_LABELED[name] + 2, replace=False)
            labels = {str(grasps.keys[i]): int(rng.integers(0, 3)) for i in picks[:-2]}
            store.label_many(name, labels, "ann")
            expected[name] = {k: (v, "human") for k, v in labels.items()}
            sim_key, auto_key = (str(grasps.keys[i]) for i in picks[-2:])
            store.label(name, sim_key, 2, "sim-runner", source="sim")
            expected[name][sim_key] = (2, "sim")
            store.label(name, auto_key, 0, "auto", source="auto")  # left out of training
    return db, root, planned, expected


def test_training_arrays_hold_the_recomputed_features_of_the_labeled_keys(labeled) -> None:
    db, root, planned, expected = labeled
    arrays = export_training_arrays(db, scenes_root=root)
    assert list(arrays["scenes"]) == sorted(BOX_SIZES)
    n = sum(len(v) for v in expected.values())
    assert arrays["X"].shape == (n, len(planned["box_a"].feature_names))
    assert arrays["X"].dtype == np.float32
    assert list(arrays["feature_names"]) == list(planned["box_a"].feature_names)
    for row in range(n):
        scene = str(arrays["scenes"][arrays["groups"][row]])
        key = str(arrays["keys"][row])
        grasps = planned[scene]
        np.testing.assert_array_equal(arrays["X"][row], grasps.features[grasps.index_of(key)])
        assert (int(arrays["y"][row]), str(arrays["sources"][row])) == expected[scene][key]
    for group, scene in enumerate(arrays["scenes"]):
        assert sorted(arrays["keys"][arrays["groups"] == group]) == sorted(expected[str(scene)])


def test_export_training_writes_an_npz_without_pickles(labeled, tmp_path: Path) -> None:
    db, root, _, _ = labeled
    with LabelStore(db) as store:
        path = export_training(store, ["box_b"], None, root, out=tmp_path / "train.npz")
        direct = export_training_arrays(db, ["box_b"], None, root)
    with np.load(path, allow_pickle=False) as saved:
        assert set(saved.files) == {"X", "y", "groups", "scenes", "keys", "sources", "feature_names"}
        for name in saved.files:
            np.testing.assert_array_equal(saved[name], direct[name])
    assert list(direct["scenes"]) == ["box_b"]


def test_auto_labels_can_be_included_on_request(labeled) -> None:
    db, root, _, expected = labeled
    arrays = export_training_arrays(db, scenes_root=root, sources=("human", "sim", "auto"))
    assert len(arrays["y"]) == sum(len(v) for v in expected.values()) + len(BOX_SIZES)
    assert (arrays["sources"] == "auto").sum() == len(BOX_SIZES)


def test_scene_folders_are_found_by_name_in_scene_json(tmp_path: Path) -> None:
    folder = save_scene(box_scene(name="renamed"), tmp_path / "some_folder")
    assert find_scene_dir("renamed", [tmp_path]) == folder
    with pytest.raises(LabelValueError, match=r"no folder or \.npz for scene 'ghost'"):
        find_scene_dir("ghost", [tmp_path])


def test_npz_scenes_are_found_by_name_and_by_recorded_path(tmp_path: Path) -> None:
    npz = save_npz(box_scene(name="in_a_file"), tmp_path / "capture.npz")
    assert find_scene_source("in_a_file", [tmp_path]) == npz
    elsewhere = save_npz(box_scene(name="far"), tmp_path / "far.npz")
    assert find_scene_source("far", [], recorded=elsewhere) == elsewhere
    # a recorded path that now holds another scene is not taken
    with pytest.raises(LabelValueError, match="'far'"):
        find_scene_source("far", [], recorded=npz)


def test_cli_npz_export(labeled, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db, root, _, expected = labeled
    out = tmp_path / "train.npz"
    capsys.readouterr()
    assert run(["labels", "export", str(db), "--format", "npz", "--scenes-root", str(root), str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["rows"] == sum(len(v) for v in expected.values())
    with np.load(out) as saved:
        assert len(saved["y"]) == sum(len(v) for v in expected.values())


def test_cli_npz_export_without_training_labels_is_an_error(tmp_path: Path) -> None:
    db = tmp_path / "empty.sqlite"
    LabelStore(db).close()
    with pytest.raises(ValueError, match="no human or sim labels"):
        run(["labels", "export", str(db), "--format", "npz", str(tmp_path / "train.npz")])
    assert not (tmp_path / "train.npz").exists()


def test_a_key_that_no_longer_fits_its_scene_names_the_scene(labeled) -> None:
    db, root, planned, _ = labeled
    grasps = planned["box_a"]
    stale = grasps.subset([0])
    stale = type(stale)(**{**{f: getattr(stale, f) for f in stale.__dataclass_fields__}, "keys": np.array(["edge:0,0:9999,9999"])})
    with LabelStore(db) as store:
        store.add_candidates("box_a", grasps.planner, stale)
        store.label("box_a", "edge:0,0:9999,9999", 2, "ann")
    with pytest.raises(LabelValueError, match=r"scene 'box_a' .*edge:0,0:9999,9999"):
        export_training_arrays(db, scenes_root=root)
