"""The CNN's rectangles in a real Chromium (issue 16 §4): choose the CNN in the Planner panel, open
the Images folder, see amber rectangles on the colour image and, after jumping to the top-1's key,
its rectangle in magenta; the labeled rectangles of the scene folder beside them in green."""

from __future__ import annotations

import io
import shutil

import numpy as np
import pytest

from app.rect_overlay import NEGATIVE_FILE, POSITIVE_FILE
from core.cnn.cornell import write_rectangles
from core.cnn.planner import rectangles_from_keys
from core.cnn.rectangles import Rectangles
from core.scene_io import static_scenes_dir
from tests.app.browser import running_server
from tests.app.ui import LOAD_TIMEOUT_MS, POLL_MS, choose, click, fill_key, goto, poll, view_only

pytestmark = pytest.mark.browser


def colour_counts(page) -> list[dict[str, int]]:
    """Per <img> on the page: how many of its shown pixels are amber, magenta and green."""
    from PIL import Image

    counts = []
    images = page.locator("img")
    for i in range(images.count()):
        image = images.nth(i)
        if not image.is_visible():
            continue
        pixels = np.asarray(Image.open(io.BytesIO(image.screenshot(timeout=LOAD_TIMEOUT_MS))).convert("RGB")).astype(int)
        r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
        counts.append({
            "amber": int(((r > 200) & (g > 140) & (g < 230) & (b < 70)).sum()),
            "magenta": int(((r > 200) & (g < 80) & (b > 200)).sum()),
            "green": int(((r < 70) & (g > 190) & (b < 70)).sum()),
        })
    return counts


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """single_000 with its labeled rectangles: the CNN's top-1 as the positive."""
    from core.planners import get_planner
    from core.scene_io import load_any

    folder = tmp_path_factory.mktemp("scenes")
    shutil.copytree(static_scenes_dir() / "single_000", folder / "single_000")
    grasps = get_planner("cnn").plan(load_any(folder / "single_000"))
    top1 = str(grasps.keys[grasps.order()[0]])
    write_rectangles(folder / "single_000" / POSITIVE_FILE, rectangles_from_keys([top1]))
    write_rectangles(folder / "single_000" / NEGATIVE_FILE, Rectangles(np.array([[100.0, 100.0]]), np.array([0.3]),
                                                                       np.array([60.0]), np.array([20.0])))
    return folder, top1


def test_the_cnn_rectangles_show_on_the_images_panel(page, scenes) -> None:
    folder, top1 = scenes
    args = ("--scene", "single_000", "--scenes-dir", str(folder), "--sample", "300", "--max-points", "20000",
            "--no-default-model")
    with running_server(*args) as (url, _):
        goto(page, url)
        view_only(page)
        choose(page, "Planner", "cnn")
        page.get_by_text("Images", exact=True).first.click(timeout=LOAD_TIMEOUT_MS)  # the folder starts closed
        page.get_by_text("Top-1 is", exact=False).first.wait_for(timeout=LOAD_TIMEOUT_MS)
        page.wait_for_function("() => document.querySelectorAll('img').length >= 4", timeout=LOAD_TIMEOUT_MS,
                               polling=POLL_MS)
        page.wait_for_timeout(1000)
        counts = colour_counts(page)
        assert any(c["amber"] > 20 for c in counts), counts  # the predicted rectangles
        assert any(c["green"] > 20 for c in counts), counts  # the labeled positive
        assert not any(c["magenta"] > 20 for c in counts), counts  # nothing selected yet
        fill_key(page, top1)
        click(page, "Jump to key")
        page.wait_for_timeout(1000)
        seen: list[list[dict[str, int]]] = []

        def selected_drawn() -> bool:  # the image arrives after the selection
            seen.append(colour_counts(page))
            return any(c["magenta"] > 20 for c in seen[-1])

        assert poll(page, selected_drawn, every_ms=2000), seen[-1]
        assert not page.errors  # type: ignore[attr-defined]
