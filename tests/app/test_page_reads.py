"""Issue 13 in real Chromium against a real `grasplab serve`: the first view shows the object,
the inspector explains, typed numbers say what they did, selection rules and sign-in wording.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from core.scene_io import load_any
from tests.app.browser import running_server
from tests.app.ui import (
    LOAD_TIMEOUT_MS,
    canvas_pixels,
    choose,
    click,
    count_line,
    fill,
    goto,
    input_values,
    open_page,
    ranked_keys_of,
    submit,
    text_input,
    wait_for_count,
    wait_for_input_value,
)

pytestmark = pytest.mark.browser
SCENE = "single_000"
SAMPLE = 200
SERVE_ARGS = ("--scene", SCENE, "--sample", str(SAMPLE), "--max-points", "20000", "--no-default-model")
OBJECT_COLOUR_DISTANCE = 40.0  # RGB distance to the object's mean colour that counts as "object"
MIN_OBJECT_SHARE = 0.01  # of the canvas' pixels, in the first view
KEY_RE = re.compile(r"edge:\d+,\d+:\d+,\d+")


@pytest.fixture(scope="module")
def ranked_keys() -> list[str]:
    return ranked_keys_of(SCENE, SAMPLE)


@pytest.fixture(scope="module")
def server():
    with running_server(*SERVE_ARGS) as (url, process):
        yield url, process


def press(page, key: str) -> None:
    page.evaluate("() => document.activeElement && document.activeElement.blur()")
    page.keyboard.press(key)


def notice(page, text: str) -> None:
    page.get_by_text(text).first.wait_for(timeout=LOAD_TIMEOUT_MS)


def test_first_view_shows_the_object_not_covered_by_glyphs(page, server, ranked_keys) -> None:
    url, _ = server
    open_page(page, url, len(ranked_keys))
    page.get_by_text(f"drawing all {len(ranked_keys)}").first.wait_for(timeout=LOAD_TIMEOUT_MS)
    assert not page.get_by_label("Camera frustum").is_checked()  # the frustum is off by default
    page.wait_for_timeout(3000)  # SwiftShader: let a few frames draw
    pixels = canvas_pixels(page).astype(np.float64)
    scene = load_any(SCENE)
    assert scene.segmentation is not None
    object_colour = scene.rgb[scene.segmentation > 0].astype(np.float64).mean(axis=0)
    table_colour = scene.rgb[scene.segmentation == 0].astype(np.float64).mean(axis=0)
    assert np.linalg.norm(object_colour - table_colour) > 2 * OBJECT_COLOUR_DISTANCE  # the oracle can tell them apart
    near_object = np.linalg.norm(pixels - object_colour, axis=2) < OBJECT_COLOUR_DISTANCE
    assert near_object.mean() > MIN_OBJECT_SHARE, f"object pixels cover {100 * near_object.mean():.2f} % of the view"
    assert page.errors == [], page.errors


def test_inspector_shows_why_with_groups_closed_and_legends(page, server, ranked_keys) -> None:
    url, _ = server
    open_page(page, url, len(ranked_keys))
    click(page, "Next")
    wait_for_input_value(page, ranked_keys[0])
    notice(page, "Heuristic score = −Σ weight × penalty")
    for term in ("width (distance from optimal)", "depth jumps along the line"):
        page.get_by_text(term).first.wait_for(timeout=LOAD_TIMEOUT_MS)
    name = page.get_by_text("dist_3d_euclidean").first
    assert not name.is_visible()  # groups start closed
    group = page.locator("summary", has_text="distance").first
    assert re.search(r"distance · \d+ features", group.inner_text())
    group.click()
    name.wait_for(timeout=LOAD_TIMEOUT_MS)  # opened: the row shows the meaning and bands beside it
    opened = page.locator("details", has=page.locator("summary", has_text="distance")).first
    opened.get_by_text("else red").first.wait_for(timeout=LOAD_TIMEOUT_MS)
    page.get_by_text("Feature plots").first.click()
    for legend in ("1st peak", "2nd peak", "contact line"):
        page.get_by_text(legend, exact=True).first.wait_for(timeout=4 * LOAD_TIMEOUT_MS)


def test_typed_numbers_say_what_they_did(page, server, ranked_keys) -> None:
    url, _ = server
    total = len(ranked_keys)
    open_page(page, url, total)
    fill(page, "Sample size", "abc")
    submit(page, "Sample size")
    notice(page, "'abc' is not a number; nothing changed")
    wait_for_input_value(page, str(SAMPLE))  # the box shows the value kept
    fill(page, "Sample size", "-5")
    click(page, "Re-plan")
    notice(page, f"-5 is outside the allowed range 10..200,000; kept {SAMPLE}")
    fill(page, "Top N (0 = all)", "-3")
    submit(page, "Top N (0 = all)")
    notice(page, "Top N: -3 is outside the allowed range 0..500; kept 0")
    wait_for_count(page, total, total)
    choose(page, "Range on", "dist_3d_euclidean")
    low = text_input(page, "Range min")
    page.wait_for_function("() => [...document.querySelectorAll('input')].some(i => /^0\\.0\\d+/.test(i.value))",
                           timeout=LOAD_TIMEOUT_MS)  # the thumbs' values are in the boxes
    lo, hi = float(low.input_value()), float(text_input(page, "Range max").input_value())
    fill(page, "Range min", f"{(lo + hi) / 2:.4f}")
    submit(page, "Range min")
    page.wait_for_function(
        "t => /showing [\\d,]+ of/.test(document.body.innerText) && !document.body.innerText.includes(`showing ${t} of ${t}`)",
        arg=f"{total:,}", timeout=LOAD_TIMEOUT_MS,
    )
    shown, all_ = count_line(page)
    assert all_ == total and 0 < shown < total
    fill(page, "Range min", "5")
    submit(page, "Range min")
    notice(page, "Range min: 5 is outside the allowed range")


def test_selection_rules_and_an_empty_view(page, server, ranked_keys) -> None:
    url, _ = server
    total = len(ranked_keys)
    open_page(page, url, total)
    fill(page, "Top N (0 = all)", "1")
    submit(page, "Top N (0 = all)")
    wait_for_count(page, 1, total)
    click(page, "Next")
    wait_for_input_value(page, ranked_keys[0])
    click(page, "Next")  # Order "score" walks the shown candidates: the one shown again
    page.wait_for_timeout(1500)
    assert ranked_keys[1] not in input_values(page)
    choose(page, "Show", "labeled")  # nothing is labeled: nothing shown
    wait_for_count(page, 0, total)
    press(page, "u")
    notice(page, f"The filters hide all {total} candidates")
    choose(page, "Scene", "single_001")  # the Key box clears on a scene switch
    page.get_by_text("single_001 ·").first.wait_for(timeout=LOAD_TIMEOUT_MS)
    page.wait_for_function("() => ![...document.querySelectorAll('input')].some(i => /^edge:/.test(i.value))",
                           timeout=LOAD_TIMEOUT_MS)


def test_sign_in_asks_for_the_token_and_says_wrong_token(page) -> None:
    with running_server(*SERVE_ARGS, "--labeling-token", "s3cret") as (url, _):
        goto(page, url)
        notice(page, "This server needs a labeling token")
        fill(page, "Your name", "eve")
        fill(page, "Labeling token", "guess")
        click(page, "Start labeling")
        notice(page, "Wrong token")
        page.get_by_text("read-only").first.wait_for(timeout=LOAD_TIMEOUT_MS)
        fill(page, "Token", "s3cret")
        submit(page, "Token")
        page.get_by_text("labeling as eve").first.wait_for(timeout=LOAD_TIMEOUT_MS)


INSPECTOR_HEIGHT_JS = """() => {
  const folder = [...document.querySelectorAll('div.mantine-Paper-root[data-with-border="true"]')]
    .find(f => f.firstElementChild && f.firstElementChild.textContent.trim() === 'Inspector');
  return folder ? folder.getBoundingClientRect().height : null;
}"""


def test_inspector_fits_in_two_screens(page) -> None:
    """Issue 13 §4: with a candidate selected and its groups closed, the Inspector folder is at
    most two screens tall at 1280×800 (it was 7–8). The server ranks with the shipped default
    model, so the inspector carries its largest bar chart (five contributions up, five down)."""
    with running_server("--scene", SCENE, "--sample", str(SAMPLE), "--max-points", "20000") as (url, _):
        open_page(page, url, SAMPLE)
        click(page, "Next")
        page.wait_for_function(
            "re => [...document.querySelectorAll('input')].some(i => new RegExp(re).test(i.value))",
            arg=KEY_RE.pattern + "$", timeout=LOAD_TIMEOUT_MS, polling=250,
        )
        notice(page, "Largest contributions (weight × standardised value), 5 up and 5 down")
        page.locator("summary", has_text="distance").first.wait_for(timeout=LOAD_TIMEOUT_MS)
        page.get_by_text("Contact pair").first.wait_for(timeout=LOAD_TIMEOUT_MS)
        viewport = page.viewport_size
        assert viewport == {"width": 1280, "height": 800}
        height = page.evaluate(INSPECTOR_HEIGHT_JS)
        assert height is not None, "no Inspector folder on the page"
        assert height > 300, f"the Inspector folder is {height:.0f} px: not filled"  # the oracle sees the content
        assert height <= 2 * viewport["height"], f"the Inspector folder is {height:.0f} px tall"
