""""Run in sim" in real Chromium: a real pybullet run in a worker process, replayed in the browser."""

from __future__ import annotations

import re

import pytest

from tests.app.browser import running_server
from tests.app.ui import LOAD_TIMEOUT_MS, choose, click, goto, sign_in

pytestmark = pytest.mark.browser
SIM_TIMEOUT_MS = 180_000


def test_run_in_sim_shows_replay_and_banner(page, tmp_path) -> None:
    log = tmp_path / "serve.log"
    with running_server("--scene", "single_000", "--sample", "200", "--max-points", "15000", log_path=log) as (url, process):
        goto(page, url)
        sign_in(page, "sim")
        page.get_by_text(re.compile(r"showing [\d,]+ of [\d,]+")).first.wait_for(timeout=LOAD_TIMEOUT_MS)
        click(page, "Next")
        page.get_by_text(re.compile(r"Heuristic score|Largest contributions")).first.wait_for(timeout=LOAD_TIMEOUT_MS)
        choose(page, "Mode", "floating")
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        page.keyboard.press("Space")
        # The outcome as a sentence (issue 13 §8), e.g. "Success: Lifted obj_1 by 15 cm."
        banner = page.get_by_text(re.compile(r"(Success|Failed): [A-Z][^·]+\. · floating mode"))
        banner.first.wait_for(timeout=SIM_TIMEOUT_MS)
        assert page.get_by_role("button", name="Play / pause").is_enabled()
        click(page, "Clear replay")
        page.wait_for_timeout(2000)
        assert process.poll() is None
    text = log.read_text()
    assert "already removed" not in text and "WARNING" not in text, text[-3000:]
    assert re.search(r"INFO grasplab\.app: sim: single_000 edge:\S+ \(floating mode\): ", text)
