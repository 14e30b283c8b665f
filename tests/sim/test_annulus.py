"""Seed 003's annulus: the generated ring's mesh, its open hole in pybullet, and the centre-point grasp on it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.grasps import Prefilter
from core.planners.centre_point import CentrePointConfig, plan_centre_points
from sim.annulus import (
    ANNULUS_OBJ,
    AnnulusSceneConfig,
    AnnulusSpec,
    annulus_sectors,
    generate_annulus_scene,
    ring_axis,
    write_annulus,
)
from sim.bullet import connect_direct, stdout_to_stderr
from sim.evaluate import marked_reason
from sim.execute import execute_grasp
from sim.objects import load_object
from sim.world import build_world

SPEC = AnnulusSpec()
CLEARANCE = CentrePointConfig().width_clearance


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_the_sectors_close_outwards_and_add_up_to_the_faceted_ring():
    vertices, faces = annulus_sectors(SPEC)
    assert vertices.shape == (SPEC.sectors, 8, 3) and faces.shape == (12, 3)
    volumes = [_signed_volume(v, faces) for v in vertices]
    assert min(volumes) > 0  # every face turns outwards: positive volume
    n = SPEC.sectors  # each sector: two triangles' annular trapezoid times the height
    expected = SPEC.height * n * 0.5 * math.sin(2 * math.pi / n) * (SPEC.outer_radius**2 - SPEC.inner_radius**2)
    assert sum(volumes) == pytest.approx(expected, rel=1e-9)
    radii = np.linalg.norm(vertices[..., :2], axis=-1)
    assert set(np.round(radii.ravel(), 9)) == {SPEC.inner_radius, SPEC.outer_radius}


def test_spec_refuses_a_hole_wider_than_the_ring():
    with pytest.raises(ValueError, match=r"AnnulusSpec\.inner_radius"):
        AnnulusSpec(inner_radius=0.03, outer_radius=0.025)
    with pytest.raises(ValueError, match=r"AnnulusSceneConfig\.pose"):
        AnnulusSceneConfig(pose="upside_down")


def test_the_hole_is_open_to_the_physics(tmp_path: Path):
    urdf = write_annulus(tmp_path)
    assert (tmp_path / ANNULUS_OBJ).read_text().count("\no sector_") == SPEC.sectors
    with stdout_to_stderr():
        client = connect_direct()
    try:
        body = load_object(client, urdf, 1.0, np.eye(4), tmp_path)  # mid-height at z = 0
        rim = 0.5 * (SPEC.inner_radius + SPEC.outer_radius)
        down = [([0.0, 0.0, 0.1], [0.0, 0.0, -0.1]), ([rim, 0.0, 0.1], [rim, 0.0, -0.1])]
        through_hole, on_rim = client.rayTestBatch([s for s, _ in down], [e for _, e in down])
        assert through_hole[0] == -1  # the convex hull of the whole ring would fill the hole
        assert on_rim[0] == body and on_rim[3][2] == pytest.approx(SPEC.height / 2.0, abs=1.5e-3)  # Bullet's 1 mm hull margin
    finally:
        client.disconnect()


@pytest.fixture(scope="module")
def lying(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("lying")
    with stdout_to_stderr():
        return generate_annulus_scene(folder, AnnulusSceneConfig(pose="lying"), seed=3, index=0), folder


def test_a_lying_ring_is_grasped_at_its_centre_with_the_opening_across_it(lying):
    scene, folder = lying
    (ring,) = scene.objects
    assert abs(ring_axis(ring.T_world_obj)[2]) > math.cos(math.radians(10))  # it lies flat
    grasps, (detail,) = plan_centre_points(scene)
    assert detail.status == "ok" and grasps.prefilter[0] == Prefilter.OK
    # At the centre: the hole's axis, within 6 mm (the camera, 55° up on one side, sees the
    # near outer wall and the far inner wall, which pull the median of the points its way).
    assert np.linalg.norm(detail.centre[:2] - ring.T_world_obj[:2, 3]) < 0.006
    assert detail.centre[2] == pytest.approx(SPEC.height, abs=0.003)  # on the top face
    T = grasps.T_world_grasp[0]
    assert T[2, 2] < -math.cos(math.radians(5))  # straight down the ring's axis
    assert abs(T[2, 1]) < math.sin(math.radians(5))  # the fingers close across it, level
    faceted = 2 * SPEC.outer_radius * math.cos(math.pi / SPEC.sectors)  # the rim's narrowest diameter
    assert faceted + CLEARANCE - 0.002 < grasps.width[0] < 2 * SPEC.outer_radius + CLEARANCE + 0.003
    with stdout_to_stderr(), build_world(scene, scene_dir=folder) as world:
        outcome = execute_grasp(world, T, float(grasps.width[0]), mode="floating", seed=0)
    assert outcome.success, outcome.sentence()


def test_a_standing_ring_is_marked_standing_with_its_reason_and_not_executed(tmp_path: Path):
    with stdout_to_stderr():
        scene = generate_annulus_scene(tmp_path, AnnulusSceneConfig(pose="standing"), seed=3, index=1)
    (ring,) = scene.objects
    assert abs(ring_axis(ring.T_world_obj)[2]) < math.sin(math.radians(10))  # on its rim
    grasps, (detail,) = plan_centre_points(scene)
    assert detail.status == "standing" and grasps.prefilter[0] == Prefilter.NOT_GRASPABLE
    assert detail.tilt_deg < CentrePointConfig().max_tilt_deg  # the curved rim fools the plane: the aspect catches it
    assert marked_reason(grasps, 0).startswith("standing (")  # what the eval records instead of running it
