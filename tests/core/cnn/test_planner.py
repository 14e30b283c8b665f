"""The "cnn" planner: registered, keys that rebuild their grasps, lazy torch, plan --planner cnn."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.cnn.model_io import save_model
from core.cnn.network import GraspNet, NetworkConfig
from core.cnn.planner import (
    DEFAULT_MODEL,
    CnnPlanner,
    parse_key,
    rectangle_keys,
    rectangles_from_keys,
)
from core.cnn.preprocess import InputConfig
from core.cnn.rectangles import Rectangles
from core.planners import get_planner, planner_entries, planner_for_key

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained (seeded) grid network: its rectangles are arbitrary but deterministic."""
    import torch

    torch.manual_seed(0)
    net = GraspNet(NetworkConfig(widths=(8, 8, 16, 16))).eval()
    return save_model(tmp_path_factory.mktemp("model") / "tiny.pt", net, InputConfig(input_size=64))


def test_registered_as_cnn():
    entry = {e.name: e for e in planner_entries()}["cnn"]
    assert entry.kind == "two_finger" and entry.key_prefix == "cnn"
    assert planner_for_key("cnn:1,2,3,4,5").name == "cnn"


def test_plan_gives_two_finger_grasps_whose_keys_rebuild_them(scene, tiny_model: Path):
    planner = get_planner("cnn", model=tiny_model, top=20)
    grasps = planner.plan(scene)
    assert grasps.kind == "two_finger" and grasps.planner == "cnn"
    assert 1 <= len(grasps) <= 20
    assert len(set(grasps.keys.tolist())) == len(grasps)
    assert np.all(np.diff(grasps.quality) <= 0)  # best first
    again = planner.plan(scene)
    np.testing.assert_array_equal(again.keys, grasps.keys)
    rebuilt = planner.features_for_keys(scene, grasps.keys[::-1].tolist())
    np.testing.assert_array_equal(rebuilt.keys, grasps.keys[::-1])
    np.testing.assert_allclose(rebuilt.T_world_grasp, grasps.T_world_grasp[::-1], atol=1e-12)
    np.testing.assert_allclose(rebuilt.width, grasps.width[::-1])
    R = grasps.T_world_grasp[:, :3, :3]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    assert np.all(grasps.width <= 0.08 + 1e-12)


def test_keys_round_trip_and_bad_keys_are_named():
    rects = Rectangles(np.array([[10.0, 20.0], [5.0, 6.0]]), np.deg2rad([-90.0, 45.0]), np.array([30.0, 12.0]),
                       np.array([8.0, 4.0]))
    keys = rectangle_keys(rects)
    assert keys.tolist() == ["cnn:10,20,-90,8,30", "cnn:5,6,45,4,12"]
    np.testing.assert_allclose(rectangles_from_keys(keys.tolist()).params(), rects.params())
    assert parse_key("cnn:1,2,3,4,5") == (1, 2, 3, 4, 5)
    for bad in ("cnn:1,2,3", "edge:1,2,3,4,5", "cnn:1,2,x,4,5", "cnn:1,2,90,4,5"):
        with pytest.raises(ValueError, match=f"key '{bad}'"):
            parse_key(bad)


def test_bad_options_and_missing_model(scene, tmp_path: Path):
    with pytest.raises(ValueError, match="top"):
        CnnPlanner(top=0)
    from core.cnn.model_io import ModelFormatError

    with pytest.raises(ModelFormatError, match=r"nope\.pt: file: not found"):
        CnnPlanner(model=tmp_path / "nope.pt").plan(scene)


def test_info_and_other_planners_import_no_torch():
    code = (
        "import sys\n"
        "from app.cli import run\n"
        "run(['info', 'single_000'])\n"
        "from core.planners import get_planner\n"
        "get_planner('cnn')\n"
        "assert 'torch' not in sys.modules, 'torch imported'\n"
        "print('ok')\n"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("ok")


def test_plan_command_with_the_shipped_model():
    assert DEFAULT_MODEL.is_file(), "models/cnn_grid.pt ships with the project (make cnn-model rebuilds it)"
    result = subprocess.run(
        [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()", "plan", "single_000", "--planner",
         "cnn", "--top", "3"], cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr
    plan = json.loads(result.stdout)
    assert plan["planner"] == "cnn" and len(plan["grasps"]) == 3
    assert all(g["key"].startswith("cnn:") and g["kind"] == "two_finger" for g in plan["grasps"])
