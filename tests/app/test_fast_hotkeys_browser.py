"""Issue 13 §2 in real Chromium: a burst of label, undo and redo hotkeys typed into the page
without waiting gives exactly the store events, on the same candidates, that a slow typist
gets (the oracle: the same keys over a raw websocket, each after the previous one's answer,
``tests.app.test_label_order.slow_typist``, shared with the raw-websocket test), the session
then goes idle with the last selection's plots sent, the page stays on one connection, and it
logs no error about a removed node.

The page runs against a real in-process server, so the test can wait until the session has
applied every key before it reads the store.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from labeling.store import LabelStore
from tests.app.raw_client import served_app
from tests.app.test_label_order import SAMPLE, SCENE, idle, key_sequence, plotted, slow_typist
from tests.app.test_labeling import wait_events
from tests.app.ui import LOAD_TIMEOUT_MS, goto, sign_in

pytestmark = pytest.mark.browser
KEYBOARD = {  # hotkey command label -> the key Playwright presses
    "Label 0 (bad)": "0", "Label 1 (mediocre)": "1", "Label 2 (perfect)": "2",
    "Undo": "Control+z", "Redo": "Control+Shift+z",
}
KEY_RE = re.compile(r"edge:\d+,\d+:\d+,\d+")
APPLY_TIMEOUT_S = 120.0  # the last key to the last event and an idle session (seconds when it works)
QUIET_S = 3.0  # idle this long after the burst: keys the page had not sent yet would have arrived


def wait_idle(app, quiet_s: float = QUIET_S, timeout: float = APPLY_TIMEOUT_S) -> None:
    """Until every session has applied its queued keys (and stays so for ``quiet_s``)."""
    deadline = time.monotonic() + timeout
    quiet_since = None
    while time.monotonic() < deadline:
        if all(idle(s) for s in app.sessions.values()):
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since > quiet_s:
                return
        else:
            quiet_since = None
        time.sleep(0.1)
    raise AssertionError("the session did not apply the keys in time")


def test_fast_hotkeys_in_the_browser_give_the_slow_typists_events(page, tmp_path: Path) -> None:
    keys = key_sequence(seed=13)
    assert {"Undo", "Redo"} <= set(keys)
    slow_events, _titles, slow_labels = slow_typist(tuple(keys))
    assert sum(e[0] == "label" for e in slow_events) == sum(k.startswith("Label") for k in keys)
    console: list[str] = []
    page.on("console", lambda msg: console.append(f"{msg.type}: {msg.text}"))

    with served_app(tmp_path, scene=SCENE, sample=SAMPLE) as app:
        goto(page, f"http://127.0.0.1:{app.port}")
        sign_in(page, "typist")
        page.get_by_text(re.compile(r"showing [\d,]+ of [\d,]+")).first.wait_for(timeout=LOAD_TIMEOUT_MS)
        page.evaluate("() => document.activeElement && document.activeElement.blur()")  # hotkeys skip text boxes
        page.keyboard.press("n")
        page.wait_for_function(
            "re => [...document.querySelectorAll('input')].some(i => new RegExp(re).test(i.value))",
            arg=KEY_RE.pattern + "$", timeout=LOAD_TIMEOUT_MS, polling=250,
        )
        wait_idle(app, quiet_s=1.0)
        sessions, connected_lines = set(app.sessions), len(console)  # before its first connection the page logs sends
        assert len(sessions) == 1, sessions
        for key in keys:
            page.keyboard.press(KEYBOARD[key])  # no wait for the page or the server
        try:
            wait_events(tmp_path / "labels.sqlite", len(slow_events), APPLY_TIMEOUT_S)
            wait_idle(app)  # and nothing more comes
        except AssertionError as exc:
            pending = {c: (s._pending, s._queue.qsize()) for c, s in app.sessions.items()}
            raise AssertionError(f"{exc}; sessions (pending, queued) {pending}; page console {console[-20:]}") from exc
        unsent = [line for line in console[connected_lines:] if "not connected" in line]
        assert set(app.sessions) == sessions and not unsent, (set(app.sessions), unsent)  # one connection
        assert plotted(app.sessions[sessions.pop()])  # the last selection's plots followed the burst
    with LabelStore(tmp_path / "labels.sqlite", create=False) as store:
        fast_events = [(e.action, e.key, e.value, e.labeler) for e in store.events()]
        fast_labels = store.current_labels(SCENE)
    assert fast_events == slow_events
    assert fast_labels == slow_labels
    assert not [e for e in page.errors if "removed" in e or "Cannot assign" in e], page.errors
