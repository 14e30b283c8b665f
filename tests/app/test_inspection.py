"""The inspection view in real Chromium against a real `grasplab serve` on a shipped scene."""

from __future__ import annotations

import numpy as np
import pytest

from tests.app.browser import running_server
from tests.app.ui import (
    LOAD_TIMEOUT_MS,
    canvas_pixels,
    choose,
    click,
    count_line,
    drag_multi_slider,
    fill_key,
    input_values,
    new_page,
    open_page,
    ranked_keys_of,
    wait_for_input_value,
)

pytestmark = pytest.mark.browser
SCENE = "single_000"
SAMPLE = 300
# The oracle below ranks by the heuristic, so the server must not pick up the default model.
SERVE_ARGS = ("--scene", SCENE, "--sample", str(SAMPLE), "--max-points", "20000", "--no-default-model")


@pytest.fixture(scope="module")
def ranked_keys() -> list[str]:
    """The candidate keys in score order, computed without the app (the oracle)."""
    return ranked_keys_of(SCENE, SAMPLE)


@pytest.fixture(scope="module")
def server():
    with running_server(*SERVE_ARGS) as (url, process):
        yield url, process


def test_loads_candidates_and_next_selects_the_best(page, server, ranked_keys) -> None:
    url, _ = server
    open_page(page, url, len(ranked_keys))
    click(page, "Next")
    page.get_by_text(ranked_keys[0]).first.wait_for(timeout=LOAD_TIMEOUT_MS)
    wait_for_input_value(page, ranked_keys[0])
    page.locator("summary", has_text="distance").first.click(timeout=LOAD_TIMEOUT_MS)  # groups start closed
    page.get_by_text("dist_3d_euclidean").first.wait_for(timeout=LOAD_TIMEOUT_MS)
    click(page, "Next")
    wait_for_input_value(page, ranked_keys[1])
    click(page, "Previous")
    wait_for_input_value(page, ranked_keys[0])


def test_colour_by_changes_pixels(page, server, ranked_keys) -> None:
    url, _ = server
    open_page(page, url, len(ranked_keys))
    page.wait_for_timeout(2000)
    before = canvas_pixels(page)
    choose(page, "Colour by", "label")  # everything unlabeled: grey
    page.get_by_text("unlabeled").first.wait_for(timeout=LOAD_TIMEOUT_MS)
    page.wait_for_timeout(3000)
    after = canvas_pixels(page)
    changed = np.abs(after.astype(int) - before.astype(int)).sum(axis=2) > 30
    assert changed.mean() > 0.001, "colour-by did not change the rendered glyphs"


def test_range_filter_changes_count(page, server, ranked_keys) -> None:
    url, _ = server
    total = len(ranked_keys)
    open_page(page, url, total)
    choose(page, "Range on", "dist_3d_euclidean")
    page.wait_for_timeout(1000)
    drag_multi_slider(page, thumb_index=0, fraction=0.5)
    page.wait_for_function(
        "t => /showing [\\d,]+ of/.test(document.body.innerText) && !document.body.innerText.includes(`showing ${t} of ${t}`)",
        arg=f"{total:,}", timeout=LOAD_TIMEOUT_MS,
    )
    shown, all_ = count_line(page)
    assert all_ == total and 0 <= shown < total


def test_two_contexts_select_independently(browser, server, ranked_keys) -> None:
    """Two browsers, one server: each selects on its own.

    Each page is opened (and its sign-in answered) before the next one starts loading, and
    buttons are pressed with ``ui.click`` (no wait for the element to hold still over
    animation frames, which two SwiftShader pages on a loaded machine draw seconds apart).
    """
    url, _ = server
    pages = []
    try:
        for _ in range(2):
            pages.append(new_page(browser))
            open_page(pages[-1], url, len(ranked_keys))
        click(pages[0], "Next")
        click(pages[1], "Previous")  # wraps to the worst candidate
        wait_for_input_value(pages[0], ranked_keys[0])
        wait_for_input_value(pages[1], ranked_keys[-1])
        assert ranked_keys[-1] not in input_values(pages[0])
        assert ranked_keys[0] not in input_values(pages[1])
    finally:
        for p in pages:
            p.context.close()


def test_failing_callback_notifies_and_page_keeps_working(page, server, ranked_keys) -> None:
    url, process = server
    open_page(page, url, len(ranked_keys))
    fill_key(page, "edge:no:such")
    click(page, "Jump to key")
    page.get_by_text("no candidate with key 'edge:no:such'").first.wait_for(timeout=LOAD_TIMEOUT_MS)
    assert process.poll() is None
    click(page, "Next")
    page.get_by_text(ranked_keys[0]).first.wait_for(timeout=LOAD_TIMEOUT_MS)
