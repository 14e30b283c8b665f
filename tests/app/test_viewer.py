"""The first viewer in a real Chromium against a real `grasplab serve`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.scene_io import save_scene
from tests.app.browser import running_server
from tests.app.ui import LOAD_TIMEOUT_MS, canvas_pixels, choose, goto, view_only
from tests.utils import box_scene

pytestmark = pytest.mark.browser


@pytest.fixture
def scenes_dir(tmp_path: Path) -> Path:
    save_scene(box_scene(name="box_small"), tmp_path / "box_small")
    save_scene(box_scene(name="box_large", box_size=0.09), tmp_path / "box_large")
    return tmp_path


def test_page_renders_and_switches_scenes(page, scenes_dir: Path) -> None:
    with running_server("--scene", "box_small", "--scenes-dir", str(scenes_dir)) as (url, _):
        goto(page, url)
        view_only(page)
        page.get_by_text("box_small ·").wait_for(timeout=LOAD_TIMEOUT_MS)
        page.wait_for_timeout(1500)
        pixels = canvas_pixels(page)
        assert pixels.std() > 5.0, "the canvas is blank"
        choose(page, "Scene", "box_large")
        page.get_by_text("box_large ·").wait_for(timeout=LOAD_TIMEOUT_MS)
        page.wait_for_timeout(1500)
        after = canvas_pixels(page)
        assert np.abs(after.astype(int) - pixels.astype(int)).mean() > 0.5, "switching scenes changed nothing"
        assert page.errors == [], page.errors


def test_broken_scene_notifies_and_server_stays_up(page, scenes_dir: Path) -> None:
    (scenes_dir / "box_large" / "depth.png").write_bytes(b"broken")
    with running_server("--scene", "box_small", "--scenes-dir", str(scenes_dir)) as (url, process):
        goto(page, url)
        view_only(page)
        page.get_by_text("box_small ·").wait_for(timeout=LOAD_TIMEOUT_MS)
        choose(page, "Scene", "box_large")
        page.get_by_text("depth.png: file: expected a PNG image").wait_for(timeout=LOAD_TIMEOUT_MS)
        assert process.poll() is None
        page.get_by_text("box_small ·").wait_for(timeout=LOAD_TIMEOUT_MS)
