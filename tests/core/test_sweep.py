"""The swept-volume check against a brute-force oracle, and the hand fit on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from core.candidates import top_down_poses
from core.grasps import GripperSpec
from core.hand_fit import fit_hand
from core.sweep import CloudIndex, SweepConfig, swept_point_counts

PANDA = GripperSpec.panda()
PREGRASP = 0.10  # m


def _oracle_counts(points: np.ndarray, T: np.ndarray, opening: np.ndarray, hand: GripperSpec,
                   pregrasp: float, enlarge: float = 0.0) -> np.ndarray:
    """One candidate at a time, every point against each swept box (fingers, palm) in its grasp frame."""
    counts = []
    for n in range(T.shape[0]):
        R, t = T[n, :3, :3], T[n, :3, 3]
        half = opening[n] / 2.0
        tip = hand.tip_offset
        root = hand.tip_offset - hand.finger_depth  # the palm's underside
        boxes = [
            ((-hand.finger_width / 2, half, root - pregrasp),
             (hand.finger_width / 2, half + hand.finger_thickness, tip)),
            ((-hand.finger_width / 2, -half - hand.finger_thickness, root - pregrasp),
             (hand.finger_width / 2, -half, tip)),
            ((-hand.palm_size[0] / 2, -hand.palm_size[1] / 2, root - hand.palm_size[2] - pregrasp),
             (hand.palm_size[0] / 2, hand.palm_size[1] / 2, root)),
        ]
        local = (points - t) @ R  # rows: R^T (p - t)
        inside = np.zeros(len(points), dtype=bool)
        for lo, hi in boxes:
            inside |= np.all((local >= np.array(lo) - enlarge) & (local <= np.array(hi) + enlarge), axis=1)
        counts.append(int(inside.sum()))
    return np.array(counts)


def random_poses(rng: np.random.Generator, n: int, top_down: bool, spread: float = 0.08) -> np.ndarray:
    """(n, 4, 4) random grasp frames (top-down with a random yaw, or any rotation), origins within ±spread."""
    T = np.tile(np.eye(4), (n, 1, 1))
    for k in range(n):
        if top_down:
            yaw = rng.uniform(0, 2 * np.pi)
            c, s = np.cos(yaw), np.sin(yaw)
            T[k, :3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.diag([1.0, -1.0, -1.0])
        else:
            q, r = np.linalg.qr(rng.normal(size=(3, 3)))
            q = q * np.sign(np.diag(r))
            T[k, :3, :3] = q if np.linalg.det(q) > 0 else -q
        T[k, :3, 3] = rng.uniform(-spread, spread, 3)
    return T


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("top_down", [True, False])
def test_swept_point_counts_match_the_brute_force_oracle(seed: int, top_down: bool) -> None:
    rng = np.random.default_rng(seed)
    points = rng.uniform(-0.15, 0.15, (400, 3))
    # Half the points near a few grasp origins, so that hits and near misses are frequent.
    T = random_poses(rng, 25, top_down)
    near = T[rng.integers(0, 25, 200), :3, 3] + rng.normal(scale=0.04, size=(200, 3))
    points = np.concatenate([points, near])
    opening = rng.uniform(0.0, PANDA.max_width, 25)
    index = CloudIndex(points)
    for enlarge in (0.0, 0.005):
        fast = swept_point_counts(index, T, opening, PANDA, PREGRASP, enlarge)
        slow = _oracle_counts(points, T, opening, PANDA, PREGRASP, enlarge)
        np.testing.assert_array_equal(fast, slow)
    assert slow.max() > 0


def test_points_on_a_box_face_count_and_an_empty_cloud_gives_zero() -> None:
    T = np.eye(4)[None]
    # The +y finger's inner face at y = 0.02 for a 40 mm opening: boundaries are inside.
    face = np.array([[0.0, 0.02, 0.0], [0.0, 0.0199, 0.0], [0.0, 0.02, PANDA.tip_offset + 1e-6]])
    assert swept_point_counts(CloudIndex(face), T, [0.04], PANDA, PREGRASP).tolist() == [1]
    assert swept_point_counts(CloudIndex(np.zeros((0, 3))), T, [0.04], PANDA, PREGRASP).tolist() == [0]


# --------------------------------------------------------------------------- hand-computed fits

GRID = 0.0025  # m, cloud spacing of the hand-made scenes


def _face(x: tuple[float, float], y: tuple[float, float], z: float) -> np.ndarray:
    xs = np.arange(x[0], x[1] + 1e-9, GRID)
    ys = np.arange(y[0], y[1] + 1e-9, GRID)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)


def _box_on_table(extra: list[np.ndarray] = ()) -> np.ndarray:
    """The visible cloud of a 50 mm cube at the origin (its top face) and the table around it."""
    table = _face((-0.2, 0.2), (-0.2, 0.2), 0.0)
    table = table[(np.abs(table[:, 0]) > 0.025) | (np.abs(table[:, 1]) > 0.025)]
    return np.concatenate([table, _face((-0.025, 0.025), (-0.025, 0.025), 0.05), *extra])


def _fit_across(points: np.ndarray, height: float = 0.05, config: SweepConfig | None = None):
    c1, c2 = np.array([[0.0, -0.025, height]]), np.array([[0.0, 0.025, height]])
    T = top_down_poses(c1, c2)
    return fit_hand(CloudIndex(points), T, np.stack([c1, c2], axis=1), 0.0, config or SweepConfig()), T


def test_a_free_box_gets_the_widest_opening_and_the_deepest_pad_depth() -> None:
    fit, _ = _fit_across(_box_on_table())
    # Pads: contact at z_tcp = -depth; the pad spans [tip - pad_length, tip], 2 mm margins.
    expected_depth = PANDA.pad_length - PANDA.tip_offset - 0.002  # 0.0178 - 0.0088 - 0.002 = 7 mm
    assert fit.depth[0] == pytest.approx(expected_depth, abs=1e-12)
    assert fit.opening[0] == pytest.approx(PANDA.max_width)
    assert fit.swept_points.tolist() == [0] and not fit.collides[0]
    np.testing.assert_allclose(fit.T_world_grasp[0, :3, 3], [0.0, 0.0, 0.05 - expected_depth])
    # Free margins: nothing beside the fingers or under the palm within the cap.
    np.testing.assert_allclose(fit.finger_margin[0], [0.010, 0.010])
    assert fit.palm_margin[0] == pytest.approx(0.010)


def test_a_neighbour_narrows_the_opening_to_its_face_minus_finger_and_clearance() -> None:
    neighbour = _face((-0.03, 0.03), (0.065, 0.115), 0.06)  # nearest point at y = 65 mm, 60 mm high
    fit, _ = _fit_across(_box_on_table([neighbour]))
    half = 0.065 - PANDA.finger_thickness - 0.002
    assert fit.opening[0] == pytest.approx(2 * half)
    assert fit.swept_points.tolist() == [0]
    assert fit.finger_margin[0, 1] == pytest.approx(0.002)  # the +y finger keeps the clearance
    assert fit.finger_margin[0, 0] == pytest.approx(0.010)


def test_a_tall_neighbour_under_the_palm_is_an_approach_collision_with_its_count() -> None:
    tall = _face((-0.03, 0.03), (0.07, 0.12), 0.12)
    fit, _ = _fit_across(_box_on_table([tall]))
    assert fit.collides[0]
    # Kept at the deepest depth and the narrowest opening (contacts + 5 mm a side).
    assert fit.opening[0] == pytest.approx(0.06)
    assert fit.depth[0] == pytest.approx(PANDA.pad_length - PANDA.tip_offset - 0.002)
    inside_palm = (np.abs(tall[:, 0]) <= PANDA.palm_size[0] / 2) & (tall[:, 1] <= PANDA.palm_size[1] / 2)
    assert fit.swept_points[0] == int(inside_palm.sum()) > 0
    assert fit.palm_margin[0] < 0


def test_a_low_pair_keeps_the_fingertips_above_the_table_and_the_contacts_on_the_pads() -> None:
    config = SweepConfig()
    for height in (0.015, 0.02, 0.03, 0.05):
        fit, _ = _fit_across(_box_on_table(), height=height, config=config)
        tip_z = fit.T_world_grasp[0, 2, 3] - PANDA.tip_offset  # top-down: the tips are below the TCP
        assert tip_z >= config.table_margin - 1e-12
        contact_z_tcp = -fit.depth[0]  # the contacts' height in the TCP frame (z down)
        pad_lo = PANDA.tip_offset - PANDA.pad_length + config.pad_margin
        assert pad_lo - 1e-12 <= contact_z_tcp <= PANDA.tip_offset - config.pad_margin + 1e-12
    # At 20 mm the table rule binds: tips exactly 5 mm above it.
    fit, _ = _fit_across(_box_on_table(), height=0.02, config=config)
    assert fit.T_world_grasp[0, 2, 3] - PANDA.tip_offset == pytest.approx(config.table_margin)


@pytest.mark.parametrize("seed", range(3))
def test_the_fit_count_is_the_check_at_the_fitted_pose_and_opening(seed: int) -> None:
    rng = np.random.default_rng(seed)
    points = np.concatenate([_box_on_table(), rng.uniform((-0.1, -0.1, 0.0), (0.1, 0.1, 0.12), (40, 3))])
    c1 = rng.uniform((-0.05, -0.05, 0.02), (0.05, 0.05, 0.08), (40, 3))
    c2 = c1 + np.concatenate([rng.normal(size=(40, 2)) * 0.02, rng.normal(size=(40, 1)) * 0.005], axis=1)
    fit = fit_hand(CloudIndex(points), top_down_poses(c1, c2), np.stack([c1, c2], axis=1), 0.0)
    oracle = _oracle_counts(points, fit.T_world_grasp, fit.opening, PANDA, PREGRASP)
    np.testing.assert_array_equal(fit.swept_points, oracle)
    oracle_enlarged = _oracle_counts(points, fit.T_world_grasp, fit.opening, PANDA, PREGRASP, SweepConfig().enlarge)
    np.testing.assert_array_equal(fit.enlarged_points, oracle_enlarged)
    assert np.all(fit.opening <= PANDA.max_width + 1e-12)
    assert fit.collides.any() and not fit.collides.all()


# --------------------------------------------------------------------------- the fit in parts


@pytest.fixture(scope="module")
def pile_fit_inputs():
    """The cloud, poses, contacts and table of a shipped pile's 10,000 sampled pairs, as the planner fits them."""
    from core.candidates import detect_edge_points, sample_indices
    from core.features import contact_table, prepare_context
    from core.planners.edge_pairs import PlannerConfig, filtered_depth, scene_cloud, surviving_pairs
    from core.scene_io import load_any

    scene, config = load_any("pile_000"), PlannerConfig()
    depth = filtered_depth(scene, config)
    context = prepare_context(scene, depth, config.features)
    contacts = contact_table(context, detect_edge_points(depth, scene.rgb, config.candidates))
    i, j = surviving_pairs(contacts, context, config.candidates)
    chosen = sample_indices(len(i), config.candidates.sample_size, seed=0)
    xyz1, xyz2 = contacts.xyz[i[chosen]], contacts.xyz[j[chosen]]
    cloud = scene_cloud(context, config.sweep.cloud_stride)
    return cloud.points, top_down_poses(xyz1, xyz2), np.stack([xyz1, xyz2], axis=1), context.table_z, config.sweep


def _fields(fit) -> dict[str, np.ndarray]:
    from dataclasses import fields

    return {f.name: getattr(fit, f.name) for f in fields(fit)}


@pytest.mark.parametrize(("workers", "parts_per_worker"), [(2, 1), (3, 1), (2, 2)])
def test_a_fit_split_across_threads_is_the_single_part_fit_bit_for_bit(
    pile_fit_inputs, workers: int, parts_per_worker: int, monkeypatch
) -> None:
    import core.hand_fit

    monkeypatch.setattr(core.hand_fit, "PARTS_PER_WORKER", parts_per_worker)
    points, T, contacts, table_z, config = pile_fit_inputs
    single = _fields(fit_hand(CloudIndex(points), T, contacts, table_z, config))
    split = _fields(fit_hand(CloudIndex(points), T, contacts, table_z, config, workers=workers))
    assert single["swept_points"].shape == (10_000,) and 0 < single["swept_points"].astype(bool).mean() < 1
    for name, value in single.items():
        assert split[name].dtype == value.dtype and split[name].tobytes() == value.tobytes(), name


def test_each_candidates_fit_depends_on_it_alone(pile_fit_inputs) -> None:
    points, T, contacts, table_z, config = pile_fit_inputs
    rows = np.random.default_rng(0).choice(len(T), 500, replace=False)
    whole = _fields(fit_hand(CloudIndex(points), T, contacts, table_z, config))
    some = _fields(fit_hand(CloudIndex(points), T[rows], contacts[rows], table_z, config, workers=2))
    for name, value in whole.items():
        np.testing.assert_array_equal(some[name], value[rows], err_msg=name)


def test_a_fit_of_fewer_candidates_than_workers_and_of_none() -> None:
    fit, _ = _fit_across(_box_on_table())
    c1, c2 = np.array([[0.0, -0.025, 0.05]]), np.array([[0.0, 0.025, 0.05]])
    many = fit_hand(CloudIndex(_box_on_table()), top_down_poses(c1, c2), np.stack([c1, c2], axis=1), 0.0, workers=4)
    assert many.opening.tolist() == fit.opening.tolist() and many.depth.tolist() == fit.depth.tolist()
    none = fit_hand(CloudIndex(_box_on_table()), np.zeros((0, 4, 4)), np.zeros((0, 2, 3)), 0.0, workers=2)
    assert none.opening.shape == (0,) and none.T_world_grasp.shape == (0, 4, 4)
    with pytest.raises(ValueError, match="workers"):
        fit_hand(CloudIndex(_box_on_table()), top_down_poses(c1, c2), np.stack([c1, c2], axis=1), 0.0, workers=0)


def test_run_parts_keeps_the_parts_order_and_raises_the_first_error_after_all_ended() -> None:
    import threading

    from core.threads import run_parts

    last_done = threading.Event()

    def part(k: int):
        def run() -> tuple[int, str, bool]:
            waited = last_done.wait(timeout=10.0) if k == 0 else True  # part 0 ends after the last
            if k == 5:
                last_done.set()
            return k, threading.current_thread().name, waited
        return run

    # Part 0 is slow: the other thread takes every other part meanwhile.
    done = run_parts([part(k) for k in range(6)], threads=2)
    assert [k for k, _, _ in done] == list(range(6)) and done[0][2]
    assert {name for k, name, _ in done if k > 0} == {done[1][1]} != {done[0][1]}
    last_done.set()
    alone = run_parts([part(k) for k in range(1, 4)], threads=1)
    assert {name for _, name, _ in alone} == {threading.current_thread().name}
    ended = []

    def broken(message: str):
        def run() -> None:
            ended.append(message)
            raise ValueError(message)
        return run

    for threads in (1, 2, 3):
        ended.clear()
        with pytest.raises(ValueError, match="first"):
            run_parts([broken("first"), lambda: ended.append("ok"), broken("last")], threads=threads)
        assert sorted(ended) == ["first", "last", "ok"]


def test_threads_asking_for_one_tree_share_it() -> None:
    import threading

    index = CloudIndex(np.random.default_rng(0).uniform(-0.1, 0.1, (5000, 3)))
    barrier = threading.Barrier(4)
    trees = []

    def ask() -> None:
        barrier.wait()
        trees.append(index.tree(2, (1.0, 0.5, 0.25)))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(trees) == 4 and all(tree is trees[0] for tree in trees)
    assert trees[0] is index.tree(2, (1.0, 0.5, 0.25)) and trees[0] is not index.tree(3, (1.0, 0.5, 0.25))
