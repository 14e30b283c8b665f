"""GripperSpec validation and the GraspSet struct of arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.grasps import GraspSet, GripperSpec, Prefilter


def _grasps(n: int = 5, seed: int = 0, n_features: int = 3) -> GraspSet:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = rng.normal(size=(n, 3))
    return GraspSet(
        planner="edge_pairs",
        kind="two_finger",
        keys=np.array([f"edge:{k},0:{k + 1},0" for k in range(n)]),
        T_world_grasp=T,
        width=rng.uniform(0.01, 0.08, n),
        contacts_world=rng.normal(size=(n, 2, 3)),
        contacts_px=rng.integers(0, 640, (n, 2, 2)).astype(np.int32),
        features=rng.normal(size=(n, n_features)).astype(np.float32),
        feature_names=tuple(f"f{k}" for k in range(n_features)),
        quality=rng.normal(size=n),
        scores=rng.normal(size=n),
        prefilter=rng.integers(0, 4, n).astype(np.int8),
    )


def test_gripper_defaults_are_the_pg70_and_panda_preset() -> None:
    pg70 = GripperSpec()
    assert (pg70.min_width, pg70.optimal_width, pg70.max_width) == (0.010, 0.060, 0.072)
    panda = GripperSpec.panda()
    assert (panda.min_width, panda.max_width) == (0.0, 0.080)
    assert panda.kind == "two_finger" and len(panda.palm_size) == 3


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"min_width": 0.08}, "min_width"),
        ({"optimal_width": 0.09}, "optimal_width"),
        ({"finger_depth": -0.01}, "finger_depth"),
        ({"kind": "five_finger"}, "kind"),
        ({"palm_size": (0.1, 0.0, 0.1)}, "palm_size"),
        ({"max_width": float("nan")}, "max_width"),
    ],
)
def test_gripper_rejects_impossible_values(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        GripperSpec(**kwargs)


def test_prefilter_codes() -> None:
    assert [int(c) for c in Prefilter][:5] == [0, 1, 2, 3, 4]
    assert Prefilter.OUTSIDE_WORKSPACE == 4 and Prefilter.TOO_NARROW.name == "TOO_NARROW"


def test_shape_validation_names_the_field() -> None:
    good = _grasps()
    with pytest.raises(ValueError, match="width"):
        GraspSet(**{**good.__dict__, "width": np.zeros(4)})
    with pytest.raises(ValueError, match="features"):
        GraspSet(**{**good.__dict__, "features": np.zeros((5, 4), dtype=np.float32)})
    with pytest.raises(ValueError, match="T_world_grasp"):
        GraspSet(**{**good.__dict__, "T_world_grasp": np.zeros((5, 3, 4))})
    with pytest.raises(ValueError, match="contacts_px"):
        GraspSet(**{**good.__dict__, "contacts_px": np.zeros((5, 3, 2))})
    with pytest.raises(ValueError, match="kind"):
        GraspSet(**{**good.__dict__, "kind": "hand"})


def test_subset_and_concat_round_trip() -> None:
    grasps = _grasps(6)
    mask = np.array([True, False, True, True, False, False])
    picked = grasps.subset(mask)
    assert len(picked) == 3 and picked.keys.tolist() == grasps.keys[mask].tolist()
    by_index = grasps.subset([5, 0])
    np.testing.assert_array_equal(by_index.features, grasps.features[[5, 0]])
    whole = GraspSet.concat([grasps.subset(np.arange(2)), grasps.subset(np.arange(2, 6))])
    for name in ("keys", "T_world_grasp", "features", "prefilter", "contacts_px"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(grasps, name))
    with pytest.raises(ValueError, match="feature_names"):
        GraspSet.concat([grasps, _grasps(2, n_features=4)])
    with pytest.raises(ValueError, match="mask"):
        grasps.subset(np.ones(3, dtype=bool))


def test_npz_round_trip_is_lossless(tmp_path: Path) -> None:
    grasps = _grasps(7)
    path = grasps.save_npz(tmp_path / "grasps.npz")
    loaded = GraspSet.load_npz(path)
    assert (loaded.planner, loaded.kind, loaded.feature_names) == (grasps.planner, grasps.kind, grasps.feature_names)
    for name in ("keys", "T_world_grasp", "width", "contacts_world", "contacts_px", "features",
                 "quality", "scores", "prefilter"):
        a, b = getattr(loaded, name), getattr(grasps, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b)
    empty = GraspSet.empty("edge_pairs", "two_finger", ("a", "b"))
    again = GraspSet.load_npz(empty.save_npz(tmp_path / "empty.npz"))
    assert len(again) == 0 and again.features.shape == (0, 2)


def test_load_npz_names_a_missing_field(tmp_path: Path) -> None:
    np.savez(tmp_path / "broken.npz", planner=np.array("x"))
    with pytest.raises(ValueError, match=r"broken\.npz: \w+: missing"):
        GraspSet.load_npz(tmp_path / "broken.npz")


def test_order_is_by_descending_score_then_key_with_nan_last() -> None:
    grasps = GraspSet(**{**_grasps(4).__dict__, "scores": np.array([1.0, np.nan, 2.0, 1.0]),
                         "keys": np.array(["edge:b", "edge:a", "edge:c", "edge:a0"]),
                         "prefilter": np.zeros(4, dtype=np.int8)})
    assert grasps.order().tolist() == [2, 3, 0, 1]
    assert grasps.index_of("edge:c") == 2
    with pytest.raises(ValueError, match="edge:zz"):
        grasps.index_of("edge:zz")


def test_a_marked_candidate_never_ranks_above_an_unmarked_one() -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        n = int(rng.integers(1, 40))
        base = _grasps(n, seed=int(rng.integers(1 << 30)))
        scores = rng.normal(size=n)
        scores[rng.random(n) < 0.2] = np.nan
        prefilter = np.where(rng.random(n) < 0.5, 0, rng.choice([1, 3, 6, 7], n)).astype(np.int8)
        grasps = GraspSet(**{**base.__dict__, "scores": scores, "prefilter": prefilter})
        order = grasps.order()
        assert sorted(order.tolist()) == list(range(n))
        marked = grasps.prefilter[order] != Prefilter.OK
        assert not np.any(np.diff(marked.astype(int)) < 0)  # once marked, marked to the end
        for block in (order[~marked], order[marked]):  # each block by descending score, NaN last
            s = np.where(np.isnan(grasps.scores[block]), -np.inf, grasps.scores[block])
            assert np.all(s[1:] <= s[:-1])
    # A marked candidate with the best score still ranks after an unmarked one with the worst.
    grasps = GraspSet(**{**_grasps(2).__dict__, "scores": np.array([9.0, np.nan]),
                         "prefilter": np.array([Prefilter.APPROACH_COLLISION, Prefilter.OK], dtype=np.int8)})
    assert grasps.order().tolist() == [1, 0]
