"""Fast hotkeys keep their order (issue 13 §2): a burst of label, undo and redo keys 5 ms apart,
sent down a raw websocket to a real in-process server, gives exactly the store events, on the
same candidates, that the same keys give when each waits for the previous one's answer (a slow
typist), and no notification the slow typist did not get; afterwards the session is idle and has
sent the plots of the last selection.

The sequence ends by selecting one candidate three times over (label, undo, redo, undo). The
session used to queue one plot callback per selection, each putting itself back while the queue
was not empty: the copies for the last selection kept each other there for ever, on a full core,
and the session never went idle (the flaky browser test of issue 13)."""

from __future__ import annotations

import asyncio
import contextlib
import functools
import random
import tempfile
from pathlib import Path

from app.config import PlannerDefaults, ServeConfig
from app.scene_view import ViewStyle
from app.server import GraspLabApp
from app.state import selected_key
from labeling.store import LabelStore
from tests.app.browser import free_port
from tests.app.raw_client import connect, run_async

SCENE = "single_000"
SAMPLE = 200
N_KEYS = 50
IDLE_TIMEOUT_S = 60.0  # the last key to an idle session (a few seconds on a loaded machine)
FAST_GAP_S = 0.005  # 5 ms between keys (issue 13 §2)
SLOW_SETTLE_S = 0.05  # a slow typist waits this long after the server has applied a key
SLOW_POLL_S = 0.02  # and looks this often whether it has
COMMANDS = {  # hotkey command label -> weight in the random sequence
    "Label 0 (bad)": 2, "Label 1 (mediocre)": 2, "Label 2 (perfect)": 2, "Undo": 2, "Redo": 1,
}
TAIL = ("Label 1 (mediocre)", "Undo", "Redo", "Undo")  # the last selection made three times in a row


def key_sequence(seed: int) -> list[str]:
    """``N_KEYS`` hotkeys: labels, undo and redo mixed (seeded), then ``TAIL``."""
    rng = random.Random(seed)
    names, weights = zip(*COMMANDS.items())
    return rng.choices(names, weights=weights, k=N_KEYS - len(TAIL)) + list(TAIL)


def idle(session) -> bool:
    """The session has applied every queued intent (and callback) and is not applying one now."""
    return session.idle()


def plotted(session) -> bool:
    """The session has sent the plots of its selection."""
    key = selected_key(session.state)
    return key is not None and session.inspector.plotted_key == key


def run_keys(tmp: Path, keys: list[str], gap_s: float | None) -> tuple[list[tuple], list[str], dict[str, int]]:
    """Type ``keys`` into a fresh server: ``gap_s`` apart, or (None) each after the last is applied.

    Returns the store's events (action, key, value, labeler), the notification titles in
    order, and the final labels. Raises unless the session goes idle within a minute of
    the last key, having sent the plots of its last selection.
    """
    db = tmp / "labels.sqlite"
    config = ServeConfig(
        scene=SCENE, port=free_port(), db=db, style=ViewStyle(max_points=3000),
        planner=PlannerDefaults(sample_size=SAMPLE),
    )
    app = GraspLabApp(config)
    titles: list[str] = []
    try:

        async def run() -> None:
            async with contextlib.AsyncExitStack() as stack:
                client, session = await connect(app, stack)
                await client.wait_until(lambda: session.state.grasps is not None and "Your name" in client.components)
                await client.update("Your name", "typist")
                await client.update("Start labeling", True)
                await client.wait_until(lambda: session.state.labeler == "typist")
                await client.trigger("Next candidate")
                await client.wait_until(lambda: session.state.selected is not None and idle(session))
                await client.collect(0.5)
                start = len(client.notifications)
                for key in keys:
                    await client.trigger(key)
                    if gap_s is not None:
                        await asyncio.sleep(gap_s)
                    else:
                        await client.wait_until(lambda: idle(session), poll=SLOW_POLL_S)
                        await client.collect(SLOW_SETTLE_S)
                await client.wait_until(lambda: idle(session), timeout=IDLE_TIMEOUT_S)
                await client.collect(1.0)
                assert idle(session) and plotted(session), "the session is busy or never sent the last selection's plots"
                titles.extend(title for title, _ in client.notifications[start:])

        run_async(run)
    finally:
        app.close()
    with LabelStore(db, create=False) as store:
        events = [(e.action, e.key, e.value, e.labeler) for e in store.events()]
        labels = store.current_labels(SCENE)
    return events, titles, labels


@functools.cache
def slow_typist(keys: tuple[str, ...]) -> tuple[list[tuple], list[str], dict[str, int]]:
    """The oracle: ``run_keys`` of ``keys``, each after the last is applied (run once per test
    session, shared by this test and the browser one)."""
    with tempfile.TemporaryDirectory(prefix="slow-typist-") as tmp:
        return run_keys(Path(tmp), list(keys), None)


def test_fast_keys_give_the_slow_typists_events(tmp_path: Path) -> None:
    keys = key_sequence(seed=13)
    assert {"Undo", "Redo"} <= set(keys) and any(k.startswith("Label") for k in keys)
    slow_events, slow_titles, slow_labels = slow_typist(tuple(keys))
    fast_events, fast_titles, fast_labels = run_keys(tmp_path, keys, FAST_GAP_S)
    n_labels = sum(k.startswith("Label") for k in keys)
    assert sum(e[0] == "label" for e in slow_events) == n_labels  # the oracle run labeled on every label key
    assert len({e[1] for e in slow_events if e[0] == "label"}) > 10  # and moved on after each
    assert fast_events == slow_events
    assert fast_labels == slow_labels
    assert fast_titles == slow_titles  # "Nothing to undo" where the slow typist got it, nothing else
    assert all(title in ("Undo", "Redo") for title in fast_titles), fast_titles
