"""SimTrace: 30 Hz frames, everything a replay needs, npz round trip."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import GraspLabError
from sim.execute import execute_grasp
from sim.trace import ARM_ROBOT_URDF, HAND_ROBOT_URDF, TRACE_HZ, SimTrace
from sim.world import World, build_world
from tests.sim.conftest import BOX, top_down_grasp
from tests.utils import box_scene

ACROSS_BOX = top_down_grasp(0.0, 0.0, BOX / 2)
OPEN = BOX + 0.02  # m, an opening 1 cm wider than the cube on each side


@pytest.fixture(scope="module")
def floating_trace(box_world: World) -> SimTrace:
    outcome = execute_grasp(box_world, ACROSS_BOX, OPEN, mode="floating", record=True)
    assert outcome.trace is not None
    return outcome.trace


def test_frames_are_30hz_of_sim_time(floating_trace: SimTrace) -> None:
    gaps = np.diff(floating_trace.times)
    # Every gap is one frame period, except the last frame forced at the end of the trial.
    np.testing.assert_allclose(gaps[:-1], 1.0 / TRACE_HZ, atol=1e-12)
    assert 0 < gaps[-1] <= 1.0 / TRACE_HZ + 1e-12
    assert floating_trace.frame_steps[-1] == floating_trace.outcome["steps"]


def test_trace_follows_the_object_up(floating_trace: SimTrace) -> None:
    z = floating_trace.object_poses[:, 0, 2, 3]
    assert z[0] == pytest.approx(BOX / 2, abs=1e-4)
    assert z[-1] - z[0] == pytest.approx(floating_trace.outcome["rise"], abs=1e-3)
    # Floating mode: the hand's pose per frame, no arm joints; the fingers close.
    assert floating_trace.robot_urdf == HAND_ROBOT_URDF
    assert np.all(np.isnan(floating_trace.arm_joints))
    assert floating_trace.fingers[0].sum() > floating_trace.fingers[-1].sum()
    assert floating_trace.T_world_base[-1, 2, 3] > floating_trace.T_world_base[0, 2, 3] - 0.1


def test_npz_round_trip(tmp_path, floating_trace: SimTrace) -> None:
    path = floating_trace.save(tmp_path / "trace.npz")
    loaded = SimTrace.load(path)
    assert loaded.allclose(floating_trace, atol=0.0)
    assert loaded.object_urdfs == ("pybullet_data:cube_small.urdf",)
    assert loaded.object_scales.tolist() == [1.0]
    assert loaded.outcome == floating_trace.outcome and loaded.outcome["reason"] == "success"


def test_arm_trace_and_rebuilt_hulls_round_trip(tmp_path) -> None:
    scene = box_scene()
    cloud = type(scene)(**{**scene.__dict__, "objects": ()})
    with build_world(cloud) as world:
        outcome = execute_grasp(world, ACROSS_BOX, OPEN, mode="arm", record=True)
    assert outcome.reason == "success", outcome.detail  # the rebuilt hull is graspable
    trace = outcome.trace
    assert trace is not None and trace.robot_urdf == ARM_ROBOT_URDF
    assert np.all(np.isfinite(trace.arm_joints))
    np.testing.assert_allclose(trace.T_world_base[0], scene.T_world_robot)
    assert trace.object_urdfs == ("hull:1",) and len(trace.hull_vertices[0]) >= 4
    loaded = SimTrace.load(trace.save(tmp_path / "arm.npz"))
    assert loaded.allclose(trace, atol=0.0)
    np.testing.assert_array_equal(loaded.hull_faces[0], trace.hull_faces[0])
    np.testing.assert_array_equal(loaded.hull_vertices[0], trace.hull_vertices[0])


def test_bad_trace_files_raise_naming_the_field(tmp_path, floating_trace: SimTrace) -> None:
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(GraspLabError, match=r"junk\.npz"):
        SimTrace.load(junk)
    path = floating_trace.save(tmp_path / "t.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "fingers"}
    np.savez(tmp_path / "partial.npz", **arrays)
    with pytest.raises(GraspLabError, match="fingers"):
        SimTrace.load(tmp_path / "partial.npz")
