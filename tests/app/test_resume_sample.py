"""Labels are never hidden by a sample (issue 13 §1): label at sample 1,000, restart the server
at 10,000, and every label is shown and counted; signing in again restores the sample size,
seed, ranker, colour-by, density and filters with the key. A real in-process server, a raw websocket
client, a real SQLite store."""

from __future__ import annotations

import time
from pathlib import Path

from app.commands.serve import served_models
from app.config import PlannerDefaults, ServeConfig
from app.scene_view import ViewStyle
from app.server import GraspLabApp
from labeling.store import LabelStore
from tests.app.browser import free_port
from tests.app.raw_client import RawViserClient, run_async

SCENE = "single_000"
SERVER_SAMPLE = 10_000
LABELING_SAMPLE = 1_000
N_LABELS = 12


async def wait_until(client: RawViserClient, predicate, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        await client.collect(0.05)
    import inspect

    raise AssertionError(f"not reached in time: {inspect.getsource(predicate).strip()}")


def idle(session) -> bool:
    """The session has applied every queued intent and is not applying one now."""
    if session._pending or not session._queue.empty() or session._planning:
        return False
    if not session._lock.acquire(blocking=False):
        return False
    session._lock.release()
    return True


def serve(db: Path) -> GraspLabApp:
    """The server ranks with the shipped default model, so the heuristic is a ranker to resume."""
    return GraspLabApp(ServeConfig(
        scene=SCENE, port=free_port(), db=db, style=ViewStyle(max_points=3000),
        planner=PlannerDefaults(sample_size=SERVER_SAMPLE), models=served_models(()),
    ))


def count_text(client: RawViserClient) -> str:
    """The filter panel's count line, as the server last sent it."""
    return next((v for v in client.contents.values() if v.startswith("showing ")), "")


def test_labels_at_a_small_sample_survive_a_restart_at_a_large_one(tmp_path: Path) -> None:
    db = tmp_path / "labels.sqlite"
    labeled: list[str] = []
    left_at: list[str] = []  # the selection when ada stopped

    app = serve(db)
    try:
        async def label_at_small_sample() -> None:
            async with RawViserClient(f"http://127.0.0.1:{app.port}") as client:
                await client.wait_until(lambda: len(app.sessions) == 1)
                session = next(iter(app.sessions.values()))
                await client.wait_until(lambda: session.state.grasps is not None and "Your name" in client.components)
                await client.update("Your name", "ada")
                await client.update("Start labeling", True)
                await client.wait_until(lambda: session.state.labeler == "ada" and idle(session))
                assert session.state.ranker != "heuristic"  # the default model
                await client.update("Ranker", "heuristic")
                await client.wait_until(lambda: idle(session) and session.state.ranker == "heuristic")
                await client.update("Sample size", "1,000")
                await client.update("Seed", "3")
                await client.update("Re-plan", True)
                await client.wait_until(lambda: idle(session) and session.state.sample_size == LABELING_SAMPLE)
                assert len(session.state.grasps) == LABELING_SAMPLE
                await client.update("Colour by", "label")
                await client.update("Glyphs drawn", "all")
                await client.update("Show", "labeled")
                await client.update("Show", "all")
                await client.trigger("Next candidate")
                await client.wait_until(lambda: session.state.selected is not None and idle(session))
                for n in range(N_LABELS):
                    labeled.append(str(session.state.grasps.keys[session.state.selected]))
                    await client.trigger(f"Label {n % 3} ({('bad', 'mediocre', 'perfect')[n % 3]})")
                    await client.wait_until(lambda n=n: idle(session) and int((session.state.labels >= 0).sum()) == n + 1)
                await client.update("Top N (0 = all)", "300")
                await client.wait_until(lambda: idle(session) and session.state.filters.top_n == 300)
                left_at.append(str(session.state.grasps.keys[session.state.selected]))
                await client.collect(1.0)

        run_async(label_at_small_sample)
    finally:
        app.close()
    with LabelStore(db, create=False) as store:
        assert set(store.current_labels(SCENE)) == set(labeled) and len(labeled) == N_LABELS

    app = serve(db)
    try:
        async def restart_at_large_sample() -> None:
            async with RawViserClient(f"http://127.0.0.1:{app.port}") as client:
                await client.wait_until(lambda: len(app.sessions) == 1)
                session = next(iter(app.sessions.values()))
                await client.wait_until(lambda: session.state.grasps is not None and idle(session))
                state = session.state
                # Before anyone signs in: the server's sample, and still every label shown and counted.
                assert state.sample_size == SERVER_SAMPLE and state.ranker != "heuristic"
                shown_keys = set(state.grasps.keys.tolist())
                assert set(labeled) <= shown_keys
                assert int((state.labels >= 0).sum()) == N_LABELS
                await client.wait_until(lambda: f"{N_LABELS} labeled" in count_text(client), timeout=10.0)
                # Signing in resumes where ada left off: sample, seed, colour, density, filters and key.
                await client.update("Your name", "ada")
                await client.update("Start labeling", True)
                await client.wait_until(lambda: state.labeler == "ada" and idle(session) and state.selected is not None)
                assert (state.sample_size, state.seed, state.ranker) == (LABELING_SAMPLE, 3, "heuristic")
                assert (state.color_by, state.density, state.filters.top_n) == ("label", "all", 300)
                assert int((state.labels >= 0).sum()) == N_LABELS
                assert str(state.grasps.keys[state.selected]) == left_at[0]
                await client.collect(0.5)
                assert client.values[client.components["Sample size"]] == "1000"  # the box shows it too

        run_async(restart_at_large_sample)
    finally:
        app.close()
