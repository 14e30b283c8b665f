"""Playwright helpers for viser's widgets (Mantine selects, buttons, multi-sliders)."""

from __future__ import annotations

import io
import re
import time
from collections.abc import Callable

import numpy as np

# SwiftShader on 2 shared cores: on a loaded machine a viser page draws one frame every few
# seconds and its sign-in modal can take minutes to arrive. A timeout only bounds a failure.
LOAD_TIMEOUT_MS = 300_000
POLL_MS = 250  # page.wait_for_function polls on a timer, not on animation frames
# The viser client sends every widget's update (a typed text, a click, Enter in a form) through
# one 50 ms throttle that keeps only the newest message: two inputs to different widgets within
# one window lose the first (a typed seed, then Re-plan: the plan ran at the old seed). A timer of
# the page's own that is due after the throttle's has fired after it, so each input helper here
# waits for one before it returns.
SETTLE_MS = 120
COUNT_RE = re.compile(r"showing ([\d,]+) of ([\d,]+)")


def new_page(browser, width: int = 1280, height: int = 800):
    """A page in a fresh browser context of that viewport, with the tests' load time-out."""
    context = browser.new_context(viewport={"width": width, "height": height})
    context.set_default_timeout(LOAD_TIMEOUT_MS)
    return context.new_page()


def canvas_pixels(page) -> np.ndarray:
    """The 3D canvas as an (H, W, 3) uint8 array."""
    from PIL import Image

    png = page.locator("canvas").first.screenshot(timeout=LOAD_TIMEOUT_MS)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def settle(page) -> None:
    """Return once the viser client has sent every input given to it so far (see SETTLE_MS)."""
    page.evaluate("ms => new Promise(done => setTimeout(done, ms))", SETTLE_MS)


def poll(page, check: Callable[[], bool], every_ms: int = 300, timeout_ms: int = LOAD_TIMEOUT_MS) -> bool:
    """Call ``check`` every ``every_ms`` until it holds (True) or ``timeout_ms`` have passed (False):
    for what the page shows without a DOM change to wait on (pixels, a re-scored legend)."""
    deadline = time.monotonic() + timeout_ms / 1000.0
    while not check():
        if time.monotonic() > deadline:
            return False
        page.wait_for_timeout(every_ms)
    return True


def choose(page, label: str, option: str) -> None:
    """Pick ``option`` in the viser dropdown labelled ``label``."""
    page.get_by_label(label, exact=True).first.click()
    page.get_by_role("option", name=option, exact=True).click()
    settle(page)


def click(page, name: str) -> None:
    """Press the viser button ``name`` once it is shown and enabled.

    The click is dispatched to the button itself: a Playwright mouse click first waits for
    the element to hold still over two animation frames, and a SwiftShader page on a
    loaded machine draws a frame only every few seconds (the cause of the two-context
    test's time-outs on "View only"). The button's own handler runs as on a real click,
    and a disabled button ignores it as it would a real one.
    """
    from playwright.sync_api import expect

    button = page.get_by_role("button", name=name, exact=True).first
    button.wait_for(state="visible", timeout=LOAD_TIMEOUT_MS)
    expect(button).to_be_enabled(timeout=LOAD_TIMEOUT_MS)
    button.dispatch_event("click")
    settle(page)


def count_line(page) -> tuple[int, int]:
    """(shown, total) from the filter panel's count line."""
    text = page.get_by_text(COUNT_RE).first.inner_text(timeout=LOAD_TIMEOUT_MS)
    match = COUNT_RE.search(text)
    assert match, text
    return int(match.group(1).replace(",", "")), int(match.group(2).replace(",", ""))


def wait_for_count(page, shown: int, total: int) -> None:
    page.get_by_text(f"showing {shown:,} of {total:,}").first.wait_for(timeout=LOAD_TIMEOUT_MS)


def drag_multi_slider(page, thumb_index: int, fraction: float, slider_index: int = 0) -> None:
    """Drag thumb ``thumb_index`` of a viser multi-slider to ``fraction`` of its track."""
    slider = page.locator(".multi-slider").nth(slider_index)
    track = slider.locator(".multi-slider-track").bounding_box()
    thumb = slider.locator(".multi-slider-thumb").nth(thumb_index).bounding_box()
    assert track and thumb
    page.mouse.move(thumb["x"] + thumb["width"] / 2, thumb["y"] + thumb["height"] / 2)
    page.mouse.down()
    page.mouse.move(track["x"] + fraction * track["width"], track["y"] + track["height"] / 2, steps=8)
    page.mouse.up()


def input_values(page) -> list[str]:
    """The values of every text input on the page."""
    return page.evaluate("() => [...document.querySelectorAll('input')].map(i => i.value)")


def wait_for_input_value(page, value: str) -> None:
    """Wait until some text input (e.g. the selection's Key box) holds ``value``."""
    page.wait_for_function(
        "v => [...document.querySelectorAll('input')].some(i => i.value === v)", arg=value,
        timeout=LOAD_TIMEOUT_MS, polling=POLL_MS,
    )


def text_input(page, label: str):
    """The text input of the viser row labelled ``label``.

    viser 1.1's text inputs do not carry the id their label points at, so the input is
    found as the one in the row beside the label.
    """
    row_label = page.locator("label", has_text=re.compile(f"^{re.escape(label)}$")).first
    return row_label.locator("xpath=../../following-sibling::div//input").first


def fill(page, label: str, text: str) -> None:
    """Type ``text`` into the viser text box labelled ``label`` (and let the client send it)."""
    text_input(page, label).fill(text, timeout=LOAD_TIMEOUT_MS)
    settle(page)


def submit(page, label: str) -> None:
    """Press Enter in the viser text box labelled ``label`` (its form's submit)."""
    text_input(page, label).press("Enter")
    settle(page)


def fill_key(page, key: str) -> None:
    """Type a key into the selection panel's Key box."""
    fill(page, "Key", key)


def view_only(page) -> None:
    """Answer the sign-in modal with "View only"."""
    click(page, "View only")


def sign_in(page, name: str, token: str | None = None) -> None:
    """Answer the sign-in modal with a labeler name (and the labeling token, when the server has one)."""
    fill(page, "Your name", name)
    if token is not None:
        fill(page, "Labeling token", token)
    click(page, "Start labeling")
    page.get_by_role("button", name="Switch labeler", exact=True).wait_for(timeout=LOAD_TIMEOUT_MS)
    wait_for_input_value(page, name)


def goto(page, url: str) -> None:
    """Navigate without waiting for the page's "load" event (its bundle loads slowly under
    load); the waits that follow are on what the page shows."""
    page.goto(url, wait_until="commit", timeout=LOAD_TIMEOUT_MS)


def open_page(page, url: str, total: int) -> None:
    """Open the app read-only and wait until all ``total`` candidates are shown."""
    goto(page, url)
    view_only(page)
    wait_for_count(page, total, total)


def ranked_keys_of(scene: str, sample: int) -> list[str]:
    """A shipped scene's candidate keys in score order, computed without the app (the tests' oracle)."""
    import dataclasses

    from core.planners.edge_pairs import PlannerConfig, plan
    from core.scene_io import load_any

    config = PlannerConfig()
    config = dataclasses.replace(config, candidates=dataclasses.replace(config.candidates, sample_size=sample))
    grasps = plan(load_any(scene), config, seed=0)
    return [str(k) for k in grasps.keys[grasps.order()]]
