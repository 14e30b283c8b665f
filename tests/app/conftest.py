"""Browser fixtures: one headless Chromium per test session, a fresh context per test.

Every page draws its 3D canvas at half resolution (viser's ``?fixedDpr=0.5``): SwiftShader
renders on the CPU, and at full resolution an idle page's frames took a core of this 2-core
machine from the server under test. The panels are laid out at full size; only the WebGL
backbuffer is smaller, so pixel checks still see every object and glyph colour.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.app.browser import CHROMIUM_ARGS, chromium_path
from tests.app.ui import LOAD_TIMEOUT_MS

CANVAS_DPR = 0.5
# Adds viser's fixedDpr search parameter before the page's scripts read it (they read it once).
FIXED_DPR_SCRIPT = f"""(() => {{
  const url = new URL(window.location.href);
  if (url.protocol.startsWith("http") && !url.searchParams.has("fixedDpr")) {{
    url.searchParams.set("fixedDpr", "{CANVAS_DPR}");
    window.history.replaceState(window.history.state, "", url);
  }}
}})();"""


class HalfResolutionBrowser:
    """The session's Chromium; each new context draws its 3D canvases at ``CANVAS_DPR``, and its
    actions and navigations wait up to ``LOAD_TIMEOUT_MS`` (a bound on failure only: on a loaded
    2-core machine a page's bundle can take minutes to load)."""

    def __init__(self, browser) -> None:
        self._browser = browser

    def new_context(self, **kwargs):
        context = self._browser.new_context(**kwargs)
        context.add_init_script(FIXED_DPR_SCRIPT)
        context.set_default_timeout(LOAD_TIMEOUT_MS)
        context.set_default_navigation_timeout(LOAD_TIMEOUT_MS)
        return context

    def __getattr__(self, name: str):
        return getattr(self._browser, name)


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS, headless=True)
        try:
            yield HalfResolutionBrowser(browser)
        finally:
            browser.close()


@pytest.fixture
def page(browser) -> Iterator[object]:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
    page.errors = errors  # type: ignore[attr-defined]
    try:
        yield page
    finally:
        context.close()
