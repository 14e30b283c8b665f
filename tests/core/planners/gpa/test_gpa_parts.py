"""GPA's parts against hand-computed values: roundness, sphericity, picking order, masks, the decision."""

from __future__ import annotations

import numpy as np

from core.grasps import Prefilter
from core.planners.gpa.candidate import Candidate
from core.planners.gpa.clustering import dbscan_groups
from core.planners.gpa.config import GPAConfig, OrderConfig
from core.planners.gpa.decision import ObjectReport, _outcome, decision_chain
from core.planners.gpa.masks import disc, disc_coverage, grid_mask
from core.planners.gpa.order import picking_order
from core.planners.gpa.segments import ObjectSegment, SceneSegments
from core.planners.gpa.shape import hull_centroid, roundness, sphericity
from core.planners.gpa.suction import sector_spread


def test_roundness_of_a_circle_is_one_and_of_a_square_pi_over_four() -> None:
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t), np.zeros_like(t)])
    assert abs(roundness(circle) - 1.0) < 1e-4
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 11)), -1).reshape(-1, 2)
    square = np.column_stack([grid, np.zeros(len(grid))])
    np.testing.assert_allclose(roundness(square), np.pi / 4, rtol=1e-9)


def test_sphericity_of_one_normal_and_of_a_sphere() -> None:
    flat = np.tile([0.0, 0.0, 1.0], (500, 1))
    # every axis fills exactly one of 200 intervals
    np.testing.assert_allclose(sphericity(flat, 200), 1 / 200)
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(20000, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    assert sphericity(sphere, 200) > 0.95  # each component is uniform on [-1, 1] (Archimedes)


def test_rho_and_phi_of_a_cube_by_hand() -> None:
    # the three visible faces of a unit cube, 300 points each, exact normals
    rng = np.random.default_rng(3)
    u, v = rng.uniform(0, 1, (2, 300))
    top = np.column_stack([u, v, np.ones(300)])
    front = np.column_stack([u, np.zeros(300), v])
    side = np.column_stack([np.ones(300), u, v])
    normals = np.repeat([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]], 300, axis=0)  # top, front, side
    # each axis holds two values (0 on two faces, +-1 on one): 2 of 200 intervals occupied
    np.testing.assert_allclose(sphericity(normals, 200), 2 / 200)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    points = np.vstack([top, front, side, np.column_stack([corners, np.ones(4)])])
    np.testing.assert_allclose(roundness(points), 4 * np.pi * 1.0 / 4.0**2)  # pi / 4


def test_rho_and_phi_of_a_hemisphere_by_hand() -> None:
    # a camera sees the upper half of a ball: x and y are uniform on [-1, 1] (Archimedes),
    # z uniform on [0, 1]: 200 + 200 + 100 of 3 x 200 intervals occupied
    rng = np.random.default_rng(4)
    normals = rng.normal(size=(60000, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals[:, 2] = np.abs(normals[:, 2])
    np.testing.assert_allclose(sphericity(normals, 200), (1 + 1 + 0.5) / 3)
    assert abs(roundness(0.03 * normals) - 1.0) < 0.01  # its shadow is a disc


def test_the_cog_estimate_is_the_footprint_centre_not_the_cloud_mean() -> None:
    # a 4 x 2 box seen from the -y side at an angle: its top (z = 1) and near face (y = 0)
    rng = np.random.default_rng(6)
    top = np.column_stack([rng.uniform(0, 4, 400), rng.uniform(0, 2, 400), np.ones(400)])
    near = np.column_stack([rng.uniform(0, 4, 400), np.zeros(400), rng.uniform(0, 1, 400)])
    top[:4, :2] = [[0, 0], [4, 0], [4, 2], [0, 2]]  # its corners seen
    points = np.vstack([top, near])
    assert points[:, 1].mean() < 0.6  # the cloud's mean leans towards the camera
    np.testing.assert_allclose(hull_centroid(points[:, :2]), [2.0, 1.0], atol=1e-9)
    segment = ObjectSegment(1, points, np.tile([0, 0, 1.0], (len(points), 1)), len(points))
    np.testing.assert_allclose(segment.centroid, [2.0, 1.0, points[:, 2].mean()], atol=1e-9)
    triangle = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0], [0.5, 0.5]])
    np.testing.assert_allclose(hull_centroid(triangle), [1.0, 1.0])
    assert hull_centroid(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])) is None  # collinear


def test_batched_dbscan_gives_each_cloud_its_own_labels() -> None:
    from sklearn.cluster import DBSCAN

    rng = np.random.default_rng(5)
    clouds = [rng.normal(0, s, size=(n, 3)) for s, n in ((0.01, 300), (0.03, 200), (0.005, 0), (0.02, 150))]
    clouds[1][:100] += 0.2  # two clusters in one cloud
    batched = dbscan_groups(clouds, 0.01, 5)
    for cloud, labels in zip(clouds, batched, strict=True):
        assert len(labels) == len(cloud)
        if not len(cloud):
            continue
        alone = DBSCAN(eps=0.01, min_samples=5).fit_predict(cloud)
        np.testing.assert_array_equal(labels < 0, alone < 0)
        # the same partition, up to numbering
        pairs = set(zip(labels[labels >= 0].tolist(), alone[alone >= 0].tolist(), strict=True))
        assert len(pairs) == len(set(alone[alone >= 0].tolist())) == len({a for a, _ in pairs})


def _segment(object_id: int, points: np.ndarray) -> ObjectSegment:
    return ObjectSegment(object_id, points, np.tile([0, 0, 1.0], (len(points), 1)), len(points))


def test_picking_order_matches_equation_one_by_hand() -> None:
    rng = np.random.default_rng(1)
    low = rng.uniform([0, 0, 0.0], [0.03, 0.03, 0.02], size=(200, 3))  # a low object
    high = rng.uniform([0.1, 0, 0.0], [0.13, 0.03, 0.06], size=(100, 3))  # a taller, smaller one
    intruder = np.array([[0.015, 0.015, 0.01]] * 50)  # 50 foreign points inside the low one's box
    scene_points = np.vstack([low, high, intruder])
    owner = np.r_[np.full(200, 1), np.full(100, 2), np.zeros(50, int)]
    segments = SceneSegments((_segment(1, low), _segment(2, high)), scene_points, owner, "test")
    terms = {t.id: t for t in picking_order(segments, 0.0, OrderConfig(continuity_eps=0.01))}
    h = {}
    for object_id, points in ((1, low), (2, high)):
        z = np.sort(points[:, 2])
        h[object_id] = z[: int(np.ceil(0.9 * len(z)))].mean()
    np.testing.assert_allclose(terms[1].height, h[1] / max(h.values()))
    np.testing.assert_allclose(terms[2].height, 1.0)
    np.testing.assert_allclose(terms[1].surroundings, 200 / 250)
    np.testing.assert_allclose(terms[2].surroundings, 1.0)
    np.testing.assert_allclose(terms[2].volume, 0.5)
    for t in terms.values():
        np.testing.assert_allclose(t.g, (t.height + 1) * t.continuity * t.surroundings * t.volume)
    order = picking_order(segments, 0.0, OrderConfig(continuity_eps=0.01))
    assert [t.g for t in order] == sorted((t.g for t in order), reverse=True)


def test_mask_opening_removes_a_one_cell_spur_and_keeps_a_block() -> None:
    block = np.stack(np.meshgrid(np.arange(20), np.arange(20)), -1).reshape(-1, 2) * 0.001
    spur = np.column_stack([np.arange(20, 30) * 0.001, np.full(10, 0.010)])
    grid = grid_mask(np.vstack([block, spur]), 0.001, 3)
    assert grid.mask.sum() == 400  # the 20 x 20 block survives, the 1-cell-wide spur does not
    centre = grid.to_cells(np.array([[0.0095, 0.0095]]))
    offsets = disc(5.0)
    assert disc_coverage(grid.mask, centre, offsets)[0] == 1.0
    edge = grid.to_cells(np.array([[0.0, 0.0095]]))
    assert disc_coverage(grid.mask, edge, offsets)[0] < 0.7


def test_sector_spread_sees_a_step_and_ignores_noise() -> None:
    rng = np.random.default_rng(2)
    offsets = rng.uniform(-0.01, 0.01, size=(4000, 2))
    offsets = offsets[np.linalg.norm(offsets, axis=1) <= 0.01]
    noise = rng.normal(0, 0.001, len(offsets))
    assert sector_spread(offsets, noise, 0.01) < 0.0003
    step = noise + np.where(offsets[:, 0] > 0.006, 0.004, 0.0)
    assert sector_spread(offsets, step, 0.01) > 0.0015


def _report(round_: bool, irregularity: float) -> ObjectReport:
    report = ObjectReport(1, 500, pick_rank=0)
    report.round, report.irregularity = round_, irregularity
    return report


def test_decision_chain_follows_figure_two() -> None:
    config = GPAConfig()
    flat, rough = config.shape.max_irregularity - 0.1, config.shape.max_irregularity + 0.1
    # round -> FTF first; not round -> SC; then Cluster for large flat faces, else BBox
    assert decision_chain(_report(True, flat), config) == ("three_finger", "cluster", "bbox")
    assert decision_chain(_report(False, flat), config) == ("suction", "cluster", "bbox")
    assert decision_chain(_report(False, rough), config) == ("suction", "bbox", "cluster")
    assert decision_chain(_report(True, rough), config) == ("three_finger", "bbox", "cluster")
    edge = decision_chain(_report(False, config.shape.max_irregularity), config)
    assert edge[1] == "cluster"  # at the threshold the faces count as large and flat


def test_a_mode_is_refused_when_it_finds_nothing_all_collide_or_its_quality_is_low() -> None:
    from collections import Counter

    def candidate(quality: float, prefilter: int = int(Prefilter.OK)) -> Candidate:
        return Candidate("sc:1:0,0,0", "suction", np.eye(4), 0.02, np.zeros((1, 3)), quality, prefilter=prefilter)

    assert _outcome([], Counter({"face too small for the cup": 3}), 0.3) == "no grasp (face too small for the cup)"
    colliding = [candidate(0.9, int(Prefilter.COLLIDING))]
    assert _outcome(colliding, Counter(), 0.3) == "all 1 grasps collide"
    assert _outcome([candidate(0.2)], Counter(), 0.3) == "best quality 0.20 < 0.3"
    assert _outcome([candidate(0.2)], Counter(), None) == ""  # single-mode planners take any quality
    assert _outcome([candidate(0.5)], Counter(), 0.3) == ""


def test_the_fingers_open_past_a_side_that_slopes_out_below_the_top() -> None:
    from core.grasps import GripperSpec
    from core.planners.gpa.config import TwoFingerConfig
    from core.planners.gpa.two_finger import finger_opening

    # a frustum: 20 mm wide at its top (z = 40 mm), 50 mm wide at z = 0, sampled on its faces
    z = np.linspace(0.0, 0.04, 41)
    half = 0.025 - 0.015 * z / 0.04
    y = np.concatenate([half, -half])
    points = np.column_stack([np.zeros(82), y, np.concatenate([z, z])])
    config, gripper = TwoFingerConfig(opening_margin=0.005), GripperSpec.panda()
    closing = np.array([0.0, 1.0, 0.0])
    # walls from the top face's contour are 20 mm apart; at a 20 mm grip height the side is 35 mm wide
    opening = finger_opening(points, np.array([0.0, 0.0, 0.02]), closing, 0.02, gripper, config)
    np.testing.assert_allclose(opening, 2 * (0.025 - 0.015 * 0.5) + 2 * 0.005)
    beside = points + np.array([0.05, 0.0, 0.0])  # out of the finger strip: only the walls count
    np.testing.assert_allclose(finger_opening(beside, np.array([0.0, 0.0, 0.02]), closing, 0.02, gripper, config),
                               0.02 + 2 * 0.005)
    assert finger_opening(points * [1, 4, 1], np.array([0.0, 0.0, 0.0]), closing, 0.02, gripper, config) is None
