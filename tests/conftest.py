"""Shared fixtures: synthetic scenes and scene folders in tmp_path; the browser tests' worker."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.scene import Scene
from core.scene_io import save_scene
from tests.utils import box_scene

BROWSER_FIXTURES = frozenset({"browser", "page"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put every test that drives Chromium in one xdist group.

    `make test` runs ``pytest -n 2 --dist loadgroup``: the browser tests then run one after
    another on one worker (one Chromium, one server at a time, as they were written for),
    while the other worker runs the rest of the suite beside them.
    """
    for item in items:
        if item.get_closest_marker("browser") is not None or BROWSER_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group("browser"))


@pytest.fixture
def scene() -> Scene:
    """A noise-free synthetic scene: a 5 cm cube on a table, seen from above."""
    return box_scene()


@pytest.fixture
def scene_dir(tmp_path: Path, scene: Scene) -> Path:
    """The synthetic scene written as a scene folder."""
    return save_scene(scene, tmp_path / "box")
