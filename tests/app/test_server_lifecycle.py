"""Server-side lifecycle with a real in-process server and a bare websocket client:
switching scenes replaces nodes instead of piling them up, and a client that goes away
leaves no session behind.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from app.scene_view import ViewStyle
from app.server import GraspLabApp, PlannerDefaults, ServeConfig
from tests.app.browser import free_port
from tests.app.raw_client import RawViserClient, run_async

SCENES = ("single_000", "single_001")


@pytest.fixture
def app(tmp_path: Path):
    config = ServeConfig(
        scene=SCENES[0], port=free_port(), db=tmp_path / "labels.sqlite",
        style=ViewStyle(max_points=5000), planner=PlannerDefaults(sample_size=100),
    )
    app = GraspLabApp(config)
    try:
        yield app
    finally:
        app.close()




def test_scene_switches_replace_nodes_and_disconnect_frees_session(app: GraspLabApp) -> None:
    url = f"http://127.0.0.1:{app.port}"
    node_counts: list[int] = []

    def session():
        return next(iter(app.sessions.values()), None)

    async def run() -> None:
        async with RawViserClient(url) as client:
            await client.wait_until(lambda: session() is not None and session().state.grasps is not None)
            await client.collect(1.0)
            for name in (SCENES[1], SCENES[0], SCENES[1], SCENES[0]):
                await client.update("Scene", name)
                await client.wait_until(lambda name=name: session().state.grasps_scene == name)
                await client.collect(1.0)
                node_counts.append(len(session().client.scene._handle_from_node_name))

    run_async(run)
    # The same scene shown twice needs the same nodes: nothing accumulates.
    assert node_counts[0] == node_counts[2] and node_counts[1] == node_counts[3], node_counts
    deadline = time.monotonic() + 30.0
    while app.sessions and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not app.sessions, "the session of a closed client is still held"


def test_sigterm_keeps_where_the_labeler_left_off(tmp_path: Path) -> None:
    """`kill` (SIGTERM, as a service manager or the test harness stops a server) is a clean stop:
    the server exits 0 and a connected labeler's last selection is in the store, although the
    session writes it only when idle and at most every half second."""
    import signal

    from labeling.store import LabelStore
    from tests.app.browser import running_server

    db = tmp_path / "labels.sqlite"
    shown: list[str] = []
    with running_server("--scene", SCENES[0], "--sample", "200", "--max-points", "3000", "--db", str(db)) as (url, process):

        async def run() -> None:
            async with RawViserClient(url) as client:
                await client.wait_until(lambda: any(text.startswith("showing ") for text in client.contents.values()))
                await client.update("Your name", "ada")
                await client.update("Start labeling", True)
                key_box = client.components["Key"]
                for _ in range(3):  # three selections in quick succession: the last is not written yet
                    before = client.values.get(key_box)
                    await client.trigger("Next candidate")
                    await client.wait_until(lambda before=before: client.values.get(key_box) not in (None, "", before))
                shown.append(str(client.values[key_box]))
                process.send_signal(signal.SIGTERM)  # while the client is still connected
                process.wait(timeout=60)

        run_async(run)
        assert process.returncode == 0
    with LabelStore(db, create=False) as store:
        resume = store.load_resume("ada")
    assert resume is not None and resume.selected_key == shown[0]


def leave_during_a_job(app: GraspLabApp, then) -> tuple[object, threading.Event]:
    """A raw client connects; its session starts a job (on the session's thread, under its lock, as
    a finished plan or sim does) that waits for the returned event, then calls ``then(session)``.
    The client leaves while the job waits; returns once its disconnect handler is closing the session."""
    started, release = threading.Event(), threading.Event()
    held: list = []

    def job() -> None:
        started.set()
        release.wait(60.0)
        then(held[0])

    async def run() -> None:
        async with RawViserClient(f"http://127.0.0.1:{app.port}") as client:
            await client.wait_until(lambda: bool(app.sessions) and next(iter(app.sessions.values())).state.grasps is not None)
            held.append(next(iter(app.sessions.values())))
            held[0]._later(job)
            await client.wait_until(started.is_set)

    run_async(run)
    deadline = time.monotonic() + 30.0
    while app.sessions and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not app.sessions
    return held[0], release


@pytest.mark.filterwarnings("ignore:Queued a GuiUpdateMessage on a closed connection")  # the job draws for a gone client
def test_shutdown_waits_for_a_session_its_client_left_mid_job(app: GraspLabApp) -> None:
    """A client leaves while its session applies a job; the server is stopped only once that job is done,
    so the job's last drawing still reaches a running event loop (it used to raise "Event loop is closed")."""
    done = threading.Event()
    errors: list[BaseException] = []

    def draw(session) -> None:
        try:
            session.scene_panel.gui.gui_filtered.value = not session.scene_panel.gui.gui_filtered.value
        except Exception as exc:  # recorded for the assertion below
            errors.append(exc)
        done.set()

    session, release = leave_during_a_job(app, draw)
    closer = threading.Thread(target=app.close)
    closer.start()
    closer.join(1.0)
    assert closer.is_alive(), "shutdown did not wait for the session that was still applying a job"
    release.set()
    closer.join(60.0)
    assert not closer.is_alive() and done.is_set()
    assert errors == []
    assert session.wait_closed(0.0)


@pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")  # the replay's first frame, for a gone client
def test_a_replay_started_by_the_last_job_of_a_leaving_client_is_stopped(app: GraspLabApp) -> None:
    """The job being applied when the client leaves starts a replay (a sim that finished with Space);
    closing the session waits for that job, then stops the replay and its thread."""
    from tests.sim.conftest import floating_box_trace

    trace = floating_box_trace()

    def replay(session) -> None:
        session.sim.player.load(trace)
        session.sim.player.speed = 0.05  # a frame every 0.67 s: the replay would outlast the session
        session.sim.player.play()

    session, release = leave_during_a_job(app, replay)
    release.set()
    assert session.wait_closed(60.0)
    player = session.sim.player
    assert player._thread is not None and not player._thread.is_alive() and not player.playing
