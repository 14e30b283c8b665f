"""Presenter mode (issue 13 §8): only labelers may present, and the presenter taken over is
told so. A real in-process server and raw websocket clients."""

from __future__ import annotations

import contextlib
from pathlib import Path

from tests.app.raw_client import RawViserClient, connect, run_async, served_app


async def sign_in(client: RawViserClient, session, name: str) -> None:
    await client.update("Your name", name)
    await client.update("Start labeling", True)
    await client.wait_until(lambda: session.state.labeler == name)


def titles(client: RawViserClient) -> list[str]:
    return [title for title, _ in client.notifications]


def test_only_labelers_present_and_the_one_taken_over_is_told(tmp_path: Path) -> None:
    with served_app(tmp_path) as app:

        async def run() -> None:
            async with contextlib.AsyncExitStack() as stack:
                viewer, _ = await connect(app, stack)
                ada, ada_session = await connect(app, stack)
                bob, bob_session = await connect(app, stack)
                await viewer.update("Present to others", True)  # nobody signed in: refused
                await viewer.wait_until(lambda: ("Who is labeling?", "Present refused: enter your name in the Labeler box first.")
                                        in viewer.notifications)
                assert app.hub.presenter is None
                await sign_in(ada, ada_session, "ada")
                await sign_in(bob, bob_session, "bob")
                await ada.update("Present to others", True)
                await ada.wait_until(lambda: app.hub.presenter == ada_session.client_id)
                assert "No longer presenting" not in titles(ada)
                await bob.update("Present to others", True)
                await bob.wait_until(lambda: app.hub.presenter == bob_session.client_id)
                await bob.wait_until(lambda: "Presenting" in titles(bob))
                await ada.wait_until(lambda: "No longer presenting" in titles(ada))
                body = dict(ada.notifications)["No longer presenting"]
                assert "took over presenting" in body
                assert "No longer presenting" not in titles(bob)

        run_async(run)
