"""Grasp adjustment (seed 004): the box model, each cost term with a known answer, the search, the stage."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from core.grasps import GraspSet, GripperSpec
from core.planners import get_stage, stage_entries
from core.planners.adjust import (
    COST_TERMS,
    TERM_FEATURES,
    TERM_UNITS,
    AdjustConfig,
    AdjustStage,
    adjust_grasp,
    adjust_on_cloud,
    box_model,
    evaluate_poses,
    prepare_cloud,
    start_poses,
    with_term_features,
)
from core.planners.adjust.cloud import PreparedCloud
from core.planners.adjust.reference import reference_costs, reference_terms
from tests.utils import box_scene

PANDA = GripperSpec.panda()
MODEL = box_model(PANDA)
CONFIG = AdjustConfig()


def top_down(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    """A top-down grasp (approach = world -z) whose closing axis is world -y turned by ``yaw``."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", yaw).as_matrix() @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [x, y, z]
    return T


def cloud_of(points_local: np.ndarray, normals_local: np.ndarray | None = None, T: np.ndarray | None = None) -> PreparedCloud:
    """A prepared cloud of given grasp-frame points (no thinning), mapped to the world by ``T``."""
    T = np.eye(4) if T is None else T
    points = np.asarray(points_local, dtype=float) @ T[:3, :3].T + T[:3, 3]
    normals = np.tile([0.0, 0.0, 1.0], (len(points), 1)) if normals_local is None else np.asarray(normals_local) @ T[:3, :3].T
    return PreparedCloud(points, normals, cKDTree(points), table_z=-1.0)


def terms_at(cloud: PreparedCloud, T: np.ndarray | None = None, T_initial: np.ndarray | None = None) -> dict[str, float]:
    T = np.eye(4) if T is None else T
    costs = evaluate_poses(cloud, MODEL, T[None], T if T_initial is None else T_initial, CONFIG)
    return dict(zip(COST_TERMS, costs.terms[0]))


def target_centre() -> np.ndarray:
    lo, hi = MODEL.box("target")
    return (lo + hi) / 2.0


# --------------------------------------------------------------------------- the box model


def test_box_model_is_sized_from_the_spec():
    lo, hi = MODEL.box("space")
    assert hi[1] - lo[1] == pytest.approx(PANDA.max_width)  # fingers fully open
    assert hi[0] - lo[0] == pytest.approx(PANDA.finger_width)
    assert hi[2] - lo[2] == pytest.approx(PANDA.finger_depth)
    for name in ("finger_neg", "finger_pos"):
        flo, fhi = MODEL.box(name)
        assert fhi[1] - flo[1] == pytest.approx(PANDA.finger_thickness)
    plo, phi = MODEL.box("palm")
    assert np.allclose(phi - plo, PANDA.palm_size)
    assert phi[2] == pytest.approx(lo[2])  # the palm's front face is the space box's back
    tlo, thi = MODEL.box("target")
    assert np.all(tlo >= lo) and np.all(thi <= hi)  # nested
    assert thi[2] < hi[2] and thi[0] < hi[0]  # recessed from the tips and the side edges
    assert np.allclose(MODEL.palm_front_centre, [0.0, 0.0, lo[2]])


def test_box_model_refuses_other_grippers():
    with pytest.raises(ValueError, match="two_finger"):
        box_model(GripperSpec(kind="suction"))


# --------------------------------------------------------------------------- each term


def test_point_cost_is_the_fourth_root_of_the_target_count():
    centre = target_centre()
    points = centre + np.array([[0.001 * k, 0.0, 0.0] for k in range(-2, 3)] * 1)  # 5 points inside
    points = np.concatenate([points, centre + [[0.0, 0.0, 0.0]] * 11])  # 16 in all
    assert terms_at(cloud_of(points))["point_cost"] == pytest.approx(16**0.25)


def test_normals_reward_normals_along_or_across_G_y_and_not_at_45_degrees():
    centre = target_centre()
    points = np.repeat(centre[None], 4, axis=0)
    diagonal = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    normals = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], diagonal])
    assert terms_at(cloud_of(points, normals))["normals"] == pytest.approx(3.0)
    theta = math.radians(30.0)  # 1 - cos²(2θ - π/2) at 30°
    tilted = np.array([[0.0, math.cos(theta), math.sin(theta)]])
    assert terms_at(cloud_of(centre[None], tilted))["normals"] == pytest.approx(1.0 - math.cos(2 * theta - math.pi / 2) ** 2)


def test_symmetry_is_min_over_max_quadrant_count_times_capped_count():
    lo, hi = MODEL.box("space")
    z = (lo[2] + hi[2]) / 2.0
    quadrant_points = {(+1, +1): 1, (-1, +1): 2, (+1, -1): 3, (-1, -1): 4}  # (sign x, sign y): count
    points = [[0.004 * sx, 0.01 * sy, z] for (sx, sy), n in quadrant_points.items() for _ in range(n)]
    assert terms_at(cloud_of(np.array(points)))["symmetry"] == pytest.approx(1 / 4 * 10)
    even = [[0.004 * sx, 0.01 * sy, z] for sx in (1, -1) for sy in (1, -1) for _ in range(6)]  # 24 points
    assert terms_at(cloud_of(np.array(even)))["symmetry"] == pytest.approx(1.0 * 20)  # capped at 20


def test_centroid_error_is_zero_for_points_centred_on_the_palm_front_and_the_distance_otherwise():
    front = MODEL.palm_front_centre
    ring = front + np.array([[0.005, 0.0, 0.0], [-0.005, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, -0.02, 0.0]])
    assert terms_at(cloud_of(ring))["centroid_error"] == pytest.approx(0.0, abs=1e-12)
    # A box centred in the target box: the error is the distance from the palm front to its centre.
    centre = target_centre()
    cube = centre + np.array([[dx, dy, dz] for dx in (-0.002, 0.002) for dy in (-0.01, 0.01) for dz in (-0.01, 0.01)])
    assert terms_at(cloud_of(cube))["centroid_error"] == pytest.approx(float(np.linalg.norm(centre - front)))


def test_collision_count_counts_palm_and_finger_points_only():
    palm_lo, palm_hi = MODEL.box("palm")
    finger_lo, finger_hi = MODEL.box("finger_pos")
    points = np.array(
        [(palm_lo + palm_hi) / 2, (palm_lo + palm_hi) / 2 + [0.01, 0.0, 0.0], (finger_lo + finger_hi) / 2, target_centre()]
    )
    assert terms_at(cloud_of(points))["collision_count"] == 3.0


def test_translation_and_rotation_costs():
    cloud = cloud_of(target_centre()[None])
    T = np.eye(4)
    moved = T.copy()
    moved[:3, 3] = [0.03, 0.0, 0.04]
    assert terms_at(cloud, moved, T)["translation_cost"] == pytest.approx(0.05**2)
    turned = np.eye(4)
    turned[:3, :3] = Rotation.from_euler("z", 45, degrees=True).as_matrix()
    assert terms_at(cloud, turned, T)["rotation_cost"] == pytest.approx(0.5**10)
    assert terms_at(cloud, T, T)["rotation_cost"] == 0.0


def test_weighted_cost_uses_the_seed_weights_and_the_table_makes_poses_infeasible():
    assert CONFIG.weights == (-0.01, -0.3, -0.1, 10.0, 1.0, 1.0, 1.0)
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.05, 0.05, size=(200, 3)) + np.array([0.5, 0.0, 0.05])
    cloud = prepare_cloud(points, 0.0, CONFIG)
    low = top_down(0.5, 0.0, 0.001)  # fingertips 1 cm below the origin: under the table
    high = top_down(0.5, 0.0, 0.06)
    costs = evaluate_poses(cloud, MODEL, np.stack([low, high]), high, CONFIG)
    assert not costs.feasible[0] and costs.total[0] == np.inf
    assert costs.feasible[1]
    assert costs.total[1] == pytest.approx(float(costs.terms[1] @ np.array(CONFIG.weights)))


def test_vectorised_cost_equals_the_naive_loop():
    rng = np.random.default_rng(7)
    points = rng.uniform([0.40, -0.08, 0.0], [0.60, 0.08, 0.10], size=(1500, 3))
    cloud = prepare_cloud(points, 0.0, CONFIG)
    T0 = top_down(0.5, 0.0, 0.04, yaw=0.3)
    poses = start_poses(T0, replace(CONFIG, search="global"))
    poses[:, :3, 3] += rng.normal(0.0, 0.01, size=(len(poses), 3))
    fast = evaluate_poses(cloud, MODEL, poses, T0, CONFIG)
    for i in range(0, len(poses), 7):
        terms, total = reference_terms(cloud.points, cloud.normals, 0.0, MODEL, poses[i], T0, CONFIG)
        assert np.allclose(fast.terms[i], terms, rtol=1e-9, atol=1e-12)
        assert fast.total[i] == pytest.approx(total) if np.isfinite(total) else fast.total[i] == np.inf


def test_points_on_a_box_face_count_as_inside_like_the_naive_loop():
    # Every corner of every box, exactly on its bounds and a hair outside: the interval
    # tables of the vectorised cost must treat the closed boxes as the per-point loop does.
    corners = np.concatenate([MODEL.corners(name) for name in ("palm", "finger_neg", "finger_pos", "space", "target")])
    outward = np.sign(corners - corners.mean(axis=0)) * 1e-9
    points = np.concatenate([corners, corners + outward, (MODEL.lower + MODEL.upper) / 2.0])
    cloud = cloud_of(points)
    fast = evaluate_poses(cloud, MODEL, np.eye(4)[None], np.eye(4), CONFIG)
    terms, _ = reference_terms(cloud.points, cloud.normals, -1.0, MODEL, np.eye(4), np.eye(4), CONFIG)
    assert np.allclose(fast.terms[0], terms, rtol=1e-12, atol=0.0)
    assert fast.terms[0][COST_TERMS.index("collision_count")] > 0


# --------------------------------------------------------------------------- the search


def bar_points(centre, size, spacing=0.002) -> np.ndarray:
    """The top and the four sides of an axis-aligned box standing on the table (what a view above sees)."""
    sx, sy, sz = size
    xs, ys, zs = (np.arange(-s / 2, s / 2 + 1e-9, spacing) for s in (sx, sy, 2 * sz))
    zs = zs[zs >= 0]
    faces = [np.array([[x, y, sz] for x in xs for y in ys])]
    faces += [np.array([[x, y, z] for x in xs for z in zs]) for y in (-sy / 2, sy / 2)]
    faces += [np.array([[x, y, z] for y in ys for z in zs]) for x in (-sx / 2, sx / 2)]
    return np.concatenate(faces) + centre


BAR = bar_points(np.array([0.5, 0.0, 0.0]), (0.10, 0.03, 0.05))


def closing_angle(T: np.ndarray) -> float:
    """Angle of the closing axis in the table plane, folded to [0°, 90°] from world y."""
    angle = abs(math.degrees(math.atan2(T[0, 1], T[1, 1]))) % 180.0
    return min(angle, 180.0 - angle)


def test_start_poses_local_and_global():
    T = top_down(0.5, 0.0, 0.03)
    local = start_poses(T, CONFIG)
    assert local.shape == (3, 4, 4) and np.allclose(local[0], T)
    assert sorted(round(closing_angle(p)) for p in local) == [0, 45, 45]
    grid = start_poses(T, replace(CONFIG, search="global"))
    assert grid.shape == (75, 4, 4) and np.allclose(grid[0], T)
    offsets = np.unique(np.round(grid[:, :2, 3] - T[:2, 3], 6), axis=0)
    assert len(offsets) == 25 and np.isclose(np.abs(offsets).max(), 0.06)


@pytest.mark.parametrize("search", ["local", "global"])
def test_adjustment_centres_and_aligns_on_a_bar(search):
    """Started 8 mm off-centre and turned 15°, the grasp ends across the bar's narrow axis, centred."""
    T = top_down(0.5, 0.008, 0.03, yaw=math.radians(15.0))
    result = adjust_grasp(BAR, 0.0, T, 0.03, PANDA, AdjustConfig(search=search))
    assert result.status == "adjusted"
    assert result.cost_after < result.cost_before
    assert abs(result.T_adjusted[1, 3]) < 0.004  # centred across the bar
    assert closing_angle(result.T_adjusted) < 8.0  # closing across the 3 cm side
    assert result.width == pytest.approx(MODEL.opening)  # run with the fingers as open as the model searched
    assert len(result.path) >= 2 and np.allclose(result.path[-1], result.T_adjusted)
    assert result.terms_after[COST_TERMS.index("collision_count")] == 0


def test_adjustment_is_deterministic_and_keeps_a_good_grasp_close():
    T = top_down(0.5, 0.0, 0.03)
    first = adjust_grasp(BAR, 0.0, T, 0.03, PANDA)
    second = adjust_grasp(BAR, 0.0, T, 0.03, PANDA)
    assert np.array_equal(first.T_adjusted, second.T_adjusted)
    assert np.linalg.norm(first.T_adjusted[:2, 3] - T[:2, 3]) < 0.01


def test_the_search_on_the_naive_cost_takes_the_same_path():
    """The vectorised cost drives the search exactly as the per-point loop does (the benchmark's baseline)."""
    T = top_down(0.5, 0.006, 0.03, yaw=math.radians(10.0))
    config = replace(CONFIG, max_steps=4)  # a short descent: the loop is slow
    cloud = prepare_cloud(bar_points(np.array([0.5, 0.0, 0.0]), (0.10, 0.03, 0.05), spacing=0.01), 0.0, config)
    fast = adjust_on_cloud(cloud, T, 0.03, PANDA, config, MODEL)
    naive = adjust_on_cloud(cloud, T, 0.03, PANDA, config, MODEL, evaluate=reference_costs)
    assert fast.status == naive.status == "adjusted"
    assert fast.evaluations == naive.evaluations
    assert np.allclose(fast.path, naive.path, atol=1e-12)
    assert np.allclose(fast.terms_after, naive.terms_after, rtol=1e-9, atol=1e-12)


def test_empty_view_is_reported_not_raised():
    result = adjust_grasp(np.zeros((0, 3)), 0.0, top_down(0.5, 0.0, 0.03), 0.03, PANDA, source="near-field view")
    assert result.status == "no_points"
    assert "near-field view" in result.reason and "points" in result.reason
    assert np.array_equal(result.T_adjusted, result.T_initial)
    table_only = np.c_[np.random.default_rng(0).uniform(0, 1, (100, 2)), np.zeros(100)]
    assert adjust_grasp(table_only, 0.0, top_down(0.5, 0.0, 0.03), 0.03, PANDA).status == "no_points"


def test_far_away_grasp_has_no_contact():
    result = adjust_grasp(BAR, 0.0, top_down(1.5, 1.0, 0.03), 0.03, PANDA)
    assert result.status == "no_contact"
    assert np.array_equal(result.T_adjusted, result.T_initial)


def test_config_refuses_bad_values():
    with pytest.raises(ValueError, match=r"AdjustConfig\.search"):
        AdjustConfig(search="everywhere")
    with pytest.raises(ValueError, match=r"AdjustConfig\.weights"):
        AdjustConfig(weights=(1.0, 2.0))
    with pytest.raises(ValueError, match=r"AdjustConfig\.step_translation"):
        AdjustConfig(step_translation=0.0)


# --------------------------------------------------------------------------- the stage


def grasp_set(poses: list[np.ndarray], scores: list[float]) -> GraspSet:
    n = len(poses)
    return GraspSet(
        planner="edge_pairs", kind="two_finger", keys=np.array([f"edge:{i},0:{i},1" for i in range(n)]),
        T_world_grasp=np.stack(poses), width=np.full(n, 0.03), contacts_world=np.zeros((n, 2, 3)),
        contacts_px=np.zeros((n, 2, 2), dtype=np.int32), features=np.zeros((n, 1), dtype=np.float32),
        feature_names=("f",), quality=np.asarray(scores, dtype=float), scores=np.asarray(scores, dtype=float),
        prefilter=np.zeros(n, dtype=np.int8),
    )


def test_stage_is_registered_and_keeps_keys_order_and_scores():
    assert {"adjust_local", "adjust_global"} <= {entry.name for entry in stage_entries()}
    scene = box_scene(0.05, width=320, height=240)  # a 5 cm cube at the origin
    poses = [top_down(0.012, 0.0, 0.03, yaw=0.4), top_down(0.01, 0.005, 0.03), top_down(0.2, 0.2, 0.03)]
    grasps = grasp_set(poses, [0.5, 0.9, 0.1])
    stage = get_stage("adjust_local", limit=2)
    adjusted = stage.apply(scene, grasps)
    assert stage.name == "adjust_local"
    assert np.array_equal(adjusted.keys, grasps.keys)
    assert np.array_equal(adjusted.scores, grasps.scores)
    assert set(stage.results) == {"edge:0,0:0,1", "edge:1,0:1,1"}  # the two best by score
    assert np.array_equal(adjusted.T_world_grasp[2], grasps.T_world_grasp[2])  # beyond the limit: untouched
    for i in (0, 1):
        assert np.linalg.norm(adjusted.T_world_grasp[i][:2, 3]) < np.linalg.norm(grasps.T_world_grasp[i][:2, 3])
        contacts = adjusted.contacts_world[i]
        assert np.allclose(contacts.mean(axis=0), adjusted.T_world_grasp[i][:3, 3])
        assert np.linalg.norm(contacts[1] - contacts[0]) == pytest.approx(adjusted.width[i])


def test_each_term_is_a_named_column_of_the_adjusted_candidates():
    scene = box_scene(0.05, width=320, height=240)
    grasps = grasp_set([top_down(0.012, 0.0, 0.03, yaw=0.4), top_down(0.2, 0.2, 0.03)], [0.9, 0.1])
    stage = AdjustStage("local", limit=1)
    stage.apply(scene, grasps)
    coloured = with_term_features(grasps, stage.results)
    assert coloured.feature_names == ("f", *TERM_FEATURES)
    assert TERM_FEATURES[:7] == tuple(f"adjust_{name}" for name in COST_TERMS) and set(TERM_UNITS) == set(TERM_FEATURES)
    result = stage.results["edge:0,0:0,1"]
    row = coloured.features[0, 1:]
    assert np.allclose(row[:7], result.terms_after, rtol=1e-6)
    assert row[7] == pytest.approx(result.cost_before, rel=1e-6) and row[8] == pytest.approx(result.cost_after, rel=1e-6)
    shift = 1000 * np.linalg.norm(result.T_adjusted[:3, 3] - grasps.T_world_grasp[0][:3, 3])
    assert row[9] == pytest.approx(shift, rel=1e-5) and shift > 0
    assert np.isnan(coloured.features[1, 1:]).all()  # not adjusted (beyond the limit)
    assert np.array_equal(coloured.T_world_grasp, grasps.T_world_grasp)  # poses stay the planner's


def test_stage_refuses_suction_sets():
    grasps = grasp_set([top_down(0.0, 0.0, 0.03)], [1.0])
    suction = GraspSet(**{**{f: getattr(grasps, f) for f in grasps.__dataclass_fields__}, "kind": "suction"})
    with pytest.raises(ValueError, match="two_finger"):
        AdjustStage().apply(box_scene(), suction)
