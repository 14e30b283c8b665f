"""The shipped demo scenes: valid, varied, small, listed in the manifest, reproducible."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.scene_io import SCENE_FILES, default_scene_name, load_scene, shipped_scene_names
from sim.objects import is_held_out
from static_scenes.regenerate import SHIPPED_SCENES, build_manifest

SCENES_DIR = Path(__file__).resolve().parents[2] / "static_scenes"
GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]
MAX_TOTAL_BYTES = 20 * 1024 * 1024  # issue 2: under 20 MB in all
KINDS = ("single", "packed", "pile")


@pytest.fixture(scope="module")
def manifest() -> dict:
    return json.loads((SCENES_DIR / "manifest.json").read_text())


def test_at_least_four_scenes_per_kind(manifest: dict) -> None:
    kinds = [entry["kind"] for entry in manifest["scenes"]]
    assert all(kinds.count(kind) >= 4 for kind in KINDS)
    names = [entry["name"] for entry in manifest["scenes"]]
    assert sorted(names) == shipped_scene_names()
    assert all(name.startswith(f"{kind}_") for name, kind in zip(names, kinds))


def test_manifest_matches_the_scene_files(manifest: dict) -> None:
    for entry in manifest["scenes"]:
        scene = load_scene(SCENES_DIR / entry["name"])  # validates the folder
        assert scene.name == entry["name"]
        assert [(o.id, o.urdf, o.scale) for o in scene.objects] == [
            (o["id"], o["urdf"], o["scale"]) for o in entry["objects"]
        ]
        assert not any(is_held_out(o.urdf) for o in scene.objects)
        assert entry["command"].startswith("grasplab generate static_scenes ")
        assert f"--kind {entry['kind']}" in entry["command"]
        assert f"--seed {entry['seed']}" in entry["command"]
    assert build_manifest(SCENES_DIR) == manifest  # nothing hand-edited or stale


def test_default_scene_is_a_rich_shipped_scene(manifest: dict) -> None:
    default = manifest["default"]
    assert default_scene_name() == default
    entry = next(e for e in manifest["scenes"] if e["name"] == default)
    assert entry["kind"] in ("packed", "pile")
    assert len(entry["objects"]) >= 4


def test_camera_poses_differ() -> None:
    poses = [load_scene(SCENES_DIR / spec.name).T_world_cam for spec in SHIPPED_SCENES]
    for kind in KINDS:
        same_kind = [T for spec, T in zip(SHIPPED_SCENES, poses) if spec.kind == kind]
        eyes = np.array([T[:3, 3] for T in same_kind])
        distances = np.linalg.norm(eyes[:, None] - eyes[None], axis=2)
        assert distances[np.triu_indices(len(eyes), 1)].min() > 0.05


def test_scenes_carry_the_default_sensor_noise() -> None:
    for spec in SHIPPED_SCENES:
        valid = load_scene(SCENES_DIR / spec.name).valid.mean()
        assert 0.85 < valid < 0.999, spec.name  # holes, occlusion bands and dropouts


def test_total_size_is_under_20_mb() -> None:
    total = sum(p.stat().st_size for p in SCENES_DIR.rglob("*") if p.is_file())
    assert total < MAX_TOTAL_BYTES


# scene.json's poses come out of the physics settle: across CPUs (OpenBLAS and libm pick kernels by
# CPU, e.g. FMA or not) they differ in the last bits, which the settle grows to ~1e-5. The images,
# quantised from those poses, come out identical; so are every string, int and shape of the JSON.
POSE_TOLERANCE = 1e-4  # metres and rotation-matrix entries; another object or pose differs by 1e-2 or more


def assert_json_close(shipped: object, fresh: object, where: str = "scene.json") -> None:
    """``fresh`` has ``shipped``'s structure and values, its floats within POSE_TOLERANCE."""
    if isinstance(shipped, dict):
        assert isinstance(fresh, dict) and list(fresh) == list(shipped), where
        for name, value in shipped.items():
            assert_json_close(value, fresh[name], f"{where}.{name}")
    elif isinstance(shipped, list):
        assert isinstance(fresh, list) and len(fresh) == len(shipped), where
        for index, (a, b) in enumerate(zip(shipped, fresh)):
            assert_json_close(a, b, f"{where}[{index}]")
    elif isinstance(shipped, float):
        assert isinstance(fresh, float) and abs(fresh - shipped) <= POSE_TOLERANCE, (where, shipped, fresh)
    else:
        assert type(fresh) is type(shipped) and fresh == shipped, (where, shipped, fresh)


def test_json_closeness_tells_a_settle_jitter_from_another_scene() -> None:
    shipped = {"name": "packed_000", "poses": [[0.5023405287823283, -0.0096564], [1, 2]]}
    assert_json_close(shipped, {"name": "packed_000", "poses": [[0.502340753091084, -0.0096601], [1, 2]]})
    for other in (
        {"name": "packed_000", "poses": [[0.5123405287823283, -0.0096564], [1, 2]]},  # 1 cm away
        {"name": "packed_001", "poses": [[0.5023405287823283, -0.0096564], [1, 2]]},
        {"name": "packed_000", "poses": [[0.5023405287823283, -0.0096564], [1, 3]]},
        {"name": "packed_000", "poses": [[0.5023405287823283], [1, 2]]},
    ):
        with pytest.raises(AssertionError):
            assert_json_close(shipped, other)


def test_manifest_command_regenerates_the_default_scene(manifest: dict, tmp_path: Path) -> None:
    name = manifest["default"]
    entry = next(e for e in manifest["scenes"] if e["name"] == name)
    argv = shlex.split(entry["command"])
    assert argv[0] == "grasplab"
    # Run the recorded command as-is from a scratch "repository root".
    result = subprocess.run(
        [*GRASPLAB, *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [f"static_scenes/{name}"]
    for file in SCENE_FILES:
        shipped, fresh = SCENES_DIR / name / file, tmp_path / "static_scenes" / name / file
        if file.endswith(".json"):
            assert_json_close(json.loads(shipped.read_text()), json.loads(fresh.read_text()), file)
        else:
            assert shipped.read_bytes() == fresh.read_bytes(), file
