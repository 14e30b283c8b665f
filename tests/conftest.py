"""Shared fixtures: synthetic scenes and scene folders in tmp_path."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.scene import Scene
from core.scene_io import save_scene
from tests.utils import box_scene


@pytest.fixture
def scene() -> Scene:
    """A noise-free synthetic scene: a 5 cm cube on a table, seen from above."""
    return box_scene()


@pytest.fixture
def scene_dir(tmp_path: Path, scene: Scene) -> Path:
    """The synthetic scene written as a scene folder."""
    return save_scene(scene, tmp_path / "box")
