"""K captures of a generated scene (seed 003 §4.3): the same clean depth, independent seeded noise."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from core.captures import fuse_captures
from core.scene import Scene
from sim.captures import noisy_captures, render_captures, render_clean_depth
from sim.scenegen import CameraConfig, SceneGenConfig, generate_scene

CONFIG = SceneGenConfig(kind="single", camera=CameraConfig(width=160, height=120, fov_y_deg=35.0))


@pytest.fixture(scope="module")
def scene_pair():
    noisy = generate_scene(CONFIG, seed=3, index=0)
    clean = generate_scene(replace(CONFIG, noise=None), seed=3, index=0)
    return noisy, clean


def test_the_clean_render_is_the_generators_clean_depth(scene_pair):
    noisy, clean = scene_pair
    assert np.array_equal(render_clean_depth(noisy), clean.depth, equal_nan=True)


def test_captures_are_independent_seeded_and_fuse_towards_the_clean_depth(scene_pair):
    noisy, clean = scene_pair
    captures = render_captures(noisy, 10, seed=5)
    assert captures.shape == (10, *noisy.shape)
    assert not np.array_equal(captures[0], captures[1], equal_nan=True)
    assert np.array_equal(captures, render_captures(noisy, 10, seed=5), equal_nan=True)
    single_error = np.nanmedian(np.abs(captures[0] - clean.depth))
    fused_error = np.nanmedian(np.abs(fuse_captures(captures, "median") - clean.depth))
    assert fused_error < 0.6 * single_error


def test_bad_requests_are_refused(scene_pair):
    noisy, _ = scene_pair
    with pytest.raises(ValueError, match="count"):
        noisy_captures(noisy.depth, 100.0, 0)
    with pytest.raises(ValueError, match="objects"):
        render_clean_depth(Scene(name="bare", rgb=noisy.rgb, depth=noisy.depth, K=noisy.K, T_world_cam=noisy.T_world_cam))


def test_generate_writes_captures_that_plan_reads(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from core.captures import capture_files, load_captures
    from core.scene_io import load_scene

    command = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()", "generate", str(tmp_path),
               "--kind", "single", "--captures", "3", "--seed", "2"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=Path(__file__).resolve().parents[2])
    assert result.returncode == 0, result.stderr
    folder = Path(result.stdout.split()[0])
    assert [p.name for p in capture_files(folder)] == ["depth_0.png", "depth_1.png", "depth_2.png"]
    scene = load_scene(folder)
    stack = load_captures(folder, 3, scene.shape, scene.depth_scale)
    assert not np.array_equal(stack[0], stack[1], equal_nan=True)
    assert np.nanmedian(np.abs(stack[0] - scene.depth)) < 0.01  # the same scene, other noise
