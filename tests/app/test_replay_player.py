"""The replay player on a real viser server and client: playing advances frames in its own thread,
and ``stop`` (a session closing) ends that thread, so no frame is drawn for a client that has gone."""

from __future__ import annotations

import threading

import viser

from app.replay import ReplayPlayer
from tests.app.browser import free_port
from tests.app.raw_client import RawViserClient, run_async
from tests.sim.conftest import floating_box_trace

SLOW = 0.05  # playback speed: a frame every 0.67 s, so a pause alone leaves the thread waiting


def test_stop_ends_the_playing_thread_and_no_frame_follows() -> None:
    trace = floating_box_trace()
    assert trace.n_frames > 3
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    frames: list[int] = []
    advanced = threading.Event()

    def on_frame(frame: int) -> None:
        frames.append(frame)
        if frame > 0:
            advanced.set()

    try:
        async def run() -> None:
            async with RawViserClient(f"http://127.0.0.1:{server.get_port()}") as client:
                await client.wait_until(lambda: bool(server.get_clients()))
                player = ReplayPlayer(next(iter(server.get_clients().values())))
                player.on_frame.append(on_frame)
                player.load(trace)
                player.speed = SLOW
                player.play()
                await client.wait_until(advanced.is_set, timeout=60.0)
                thread = player._thread
                player.stop()
                assert thread is not None and not thread.is_alive(), "stop left the playing thread running"
                drawn = len(frames)
                await client.collect(1.5)  # two frame periods at SLOW
                assert len(frames) == drawn, "a frame was drawn after stop"
                assert frames == sorted(frames) and frames[0] == 0

        run_async(run)
    finally:
        server.stop()
