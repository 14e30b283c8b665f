"""Training from a store: the clear refusals, and a model saved beside the store."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from core.planners.edge_pairs import PlannerConfig, plan
from core.ranking import load_model
from core.scene_io import load_any, resolve_scene, save_npz, scene_content_hash, scene_identity
from labeling.rules import segmentation_labels
from labeling.store import LabelStore
from labeling.train import TrainingDataError, model_path_for, train_from_store

SAMPLE = 150


def label_scene(store: LabelStore, name: str, config: PlannerConfig, only_zero: bool = False) -> None:
    scene = load_any(name)
    grasps = plan(scene, config, seed=0)
    store.register_scene(name, scene_content_hash(resolve_scene(name)))
    store.add_candidates(name, grasps.planner, grasps)
    labels = np.zeros(len(grasps), int) if only_zero else segmentation_labels(scene, grasps, config.gripper)
    store.label_many(name, dict(zip(grasps.keys.tolist(), labels.tolist())), "rule", "human")


@pytest.fixture
def config() -> PlannerConfig:
    base = PlannerConfig()
    return dataclasses.replace(base, candidates=dataclasses.replace(base.candidates, sample_size=SAMPLE))


def test_one_labeled_scene_is_refused(tmp_path: Path, config: PlannerConfig) -> None:
    with LabelStore(tmp_path / "labels.sqlite") as store:
        label_scene(store, "single_000", config)
        with pytest.raises(TrainingDataError, match="at least 2 scenes, found 1"):
            train_from_store(store, config)


def test_no_label_2_is_refused(tmp_path: Path, config: PlannerConfig) -> None:
    with LabelStore(tmp_path / "labels.sqlite") as store:
        label_scene(store, "single_000", config, only_zero=True)
        label_scene(store, "single_001", config, only_zero=True)
        with pytest.raises(TrainingDataError, match="no candidate is labeled 2"):
            train_from_store(store, config)


def test_two_scenes_train_and_save_beside_the_store(tmp_path: Path, config: PlannerConfig) -> None:
    db = tmp_path / "labels.sqlite"
    with LabelStore(db) as store:
        label_scene(store, "single_000", config)
        label_scene(store, "single_002", config)
        result = train_from_store(store, config)
    assert not result.cross_validated and result.n_scenes == 2
    assert {row.ranker for row in result.rows} == {"ndcg", "pairwise", "pointwise", "heuristic"}
    assert result.selected == "ndcg" and result.model_path == model_path_for(db) == tmp_path / "labels.model.json"
    assert type(load_model(result.model_path)).__name__ == "NDCGRankSVM"


def test_an_npz_scene_labeled_by_identity_trains(tmp_path: Path, config: PlannerConfig) -> None:
    """The browser's .npz case: registered by scene_identity from a file outside any scenes root."""
    (tmp_path / "elsewhere").mkdir()
    npz = save_npz(load_any("single_000"), tmp_path / "elsewhere" / "capture.npz")
    db = tmp_path / "labels.sqlite"
    with LabelStore(db) as store:
        scene = load_any(npz)
        identity = scene_identity(scene, path=npz)
        store.register_identity(identity)
        assert store.scene("single_000").source == str(npz.resolve())
        grasps = plan(scene, config, seed=0)
        store.add_candidates(identity.name, grasps.planner, grasps)
        labels = segmentation_labels(scene, grasps, config.gripper)
        store.label_many(identity.name, dict(zip(grasps.keys.tolist(), labels.tolist())), "rule", "human")
        label_scene(store, "single_002", config)
        result = train_from_store(store, config)
    assert result.n_scenes == 2 and result.n_candidates > 0
