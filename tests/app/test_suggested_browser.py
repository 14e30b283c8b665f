""""After a label: suggested" end to end (issue 11 §4): a real in-process server and a raw websocket
client; after each label the selection is the k-center pick of core.ranking.active.diverse_next on the
session's (then the live ranker's) suggestion pool, and the live ranker refits after 10 labels without blocking labeling."""

from __future__ import annotations

import contextlib
import zlib
from pathlib import Path

import numpy as np

from app.colormap import UNLABELED
from core.grasps import Prefilter
from core.ranking.active import diverse_next
from tests.app.raw_client import connect, run_async, served_app
from tests.app.test_label_order import idle

SCENE = "single_000"
SAMPLE = 200


def expected_next(session, scores) -> int | None:
    """The oracle: diverse_next on the session's arrays (shown, prefilter OK), seeded by the scene's name."""
    state = session.state
    eligible = state.mask & (state.grasps.prefilter == Prefilter.OK)
    seed = zlib.crc32(state.grasps_scene.encode())
    return diverse_next(state.grasps.features, scores, state.labels != UNLABELED, eligible, seed)


def test_suggested_selects_the_diverse_pick_then_follows_the_live_ranker(tmp_path: Path) -> None:
    with served_app(tmp_path, SCENE, SAMPLE) as app:
        async def run() -> None:
            async with contextlib.AsyncExitStack() as stack:
                client, session = await connect(app, stack)
                await client.wait_until(lambda: session.state.grasps is not None and "Your name" in client.components)
                await client.update("Your name", "suggester")
                await client.update("Start labeling", True)
                await client.wait_until(lambda: session.state.labeler == "suggester")
                await client.update("After a label", "suggested")
                await client.wait_until(lambda: session.state.advance == "suggested")
                await client.trigger("Next candidate")
                await client.wait_until(lambda: session.state.selected is not None and idle(session))
                live = app.services.live
                for n in range(live.every):
                    await client.trigger("Label 2 (perfect)" if n % 2 else "Label 0 (bad)")
                    await client.wait_until(lambda n=n: int(np.sum(session.state.labels != UNLABELED)) == n + 1
                                     and idle(session))
                    if live.current is None:  # before the first refit: the session's own scores
                        assert session.state.selected == expected_next(session, session.state.grasps.scores)
                assert live.wait(240) and live.current is not None and live.current.n_labels == live.every
                await client.trigger("Label 2 (perfect)")
                await client.wait_until(lambda: int(np.sum(session.state.labels != UNLABELED)) == live.every + 1
                                 and idle(session))
                live_scores = app.services.live_scores(session.state.grasps)
                assert live_scores is not None
                assert session.state.selected == expected_next(session, live_scores)
                assert session.state.labels[session.state.selected] == UNLABELED

        run_async(run)
