"""The live ranker refits in the background every N labels, on the store's real labels."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.live import LiveRanker, fit_live
from core.features.registry import FEATURE_NAMES
from core.planners.edge_pairs import PlannerConfig, plan
from core.ranking import score_grasps
from core.ranking.dataset import training_data_from_arrays
from core.scene_io import save_scene, scene_identity
from labeling.store import LabelStore
from labeling.training_set import training_arrays
from tests.core.synthetic import box_on_table


def _labeled_store(tmp_path: Path, n_labels: int):
    from dataclasses import replace

    scene = box_on_table(0.05)
    folder = save_scene(scene, tmp_path / "box")
    config = PlannerConfig()
    config = replace(config, candidates=replace(config.candidates, sample_size=300))
    grasps = plan(scene, config, seed=0)
    store = LabelStore(tmp_path / "labels.sqlite")
    identity = scene_identity(folder)
    store.register_identity(identity)
    store.add_candidates(identity.name, grasps.planner, grasps)
    # Labels by a known rule: 2 for the widest contact pairs, 0 for the rest.
    width = grasps.features[:, FEATURE_NAMES.index("dist_3d_euclidean")]
    chosen = np.argsort(-width)[:: max(1, len(grasps) // n_labels)][:n_labels]
    cut = np.median(width[chosen])
    for i in chosen:
        store.label(identity.name, str(grasps.keys[i]), 2 if width[i] > cut else 0, "tester", "human")
    return store, grasps, folder


def test_a_fit_starts_every_n_labels_and_learns_the_labels(tmp_path: Path) -> None:
    store, grasps, folder = _labeled_store(tmp_path, 20)
    live = LiveRanker(lambda: training_arrays(store, scenes_root=[folder.parent]), every=10, source=str(store.path))
    assert live.current is None
    assert [live.note_labels() for _ in range(9)] == [False] * 9  # not yet
    assert live.note_labels() is True  # the 10th starts a fit
    assert live.wait(120)
    first = live.current
    assert first is not None and first.version == 1 and first.n_labels == 20 and first.n_scenes == 1
    # It learned the rule: the candidates labeled 2 score above those labeled 0.
    labels = store.current_labels(scene_identity(folder).name)
    scores = dict(zip(grasps.keys.tolist(), score_grasps(first.model, grasps)))
    good = [scores[k] for k, v in labels.items() if v == 2]
    bad = [scores[k] for k, v in labels.items() if v == 0]
    assert min(good) > max(bad)
    for _ in range(10):
        live.note_labels()
    assert live.wait(120)
    assert live.current is not None and live.current.version == 2
    store.close()


def test_no_fit_without_two_different_labels(tmp_path: Path) -> None:
    store, _, folder = _labeled_store(tmp_path, 2)
    arrays = training_arrays(store, scenes_root=[folder.parent])
    data = training_data_from_arrays(arrays, "store")
    one_value = data.y.copy()
    one_value[:] = 2
    assert fit_live(data) is not None
    assert fit_live(type(data)(**{**data.__dict__, "y": one_value})) is None
    empty = LiveRanker(lambda: {"y": np.zeros(0)}, every=1)
    assert empty.refit_now() is None and empty.current is None
    store.close()


def test_a_failing_refit_keeps_the_previous_model_and_says_why(tmp_path: Path) -> None:
    store, _, folder = _labeled_store(tmp_path, 20)
    calls = {"n": 0}

    def arrays():
        calls["n"] += 1
        if calls["n"] > 1:
            raise OSError("disk gone")
        return training_arrays(store, scenes_root=[folder.parent])

    live = LiveRanker(arrays, every=1, source="labels.sqlite")
    assert live.refit_now() is not None
    assert live.refit_now() is None
    assert live.current is not None and live.current.version == 1
    assert "labels.sqlite" in live.last_error and "disk gone" in live.last_error
    store.close()
