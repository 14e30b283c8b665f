"""Bad input at the door, in the server (issue 12 §3): a client opening each malformed
catalogue scene gets one notice naming the file and the field; the server stays up, the
client keeps its scene, and no stored label is lost."""

from __future__ import annotations

import contextlib
import shutil
import sqlite3
from pathlib import Path

import pytest

from app.config import PlannerBounds, PlannerDefaults, ServeConfig
from app.scene_view import ViewStyle
from app.server import GraspLabApp
from core.scene_io import static_scenes_dir
from labeling.store import LabelStore
from tests.app.bad_scenes import BAD_SCENES, expected_error
from tests.app.browser import free_port
from tests.app.raw_client import connect, run_async
from tests.app.test_boundary import sign_in

SCENE = "single_000"
SAMPLE = 100


def bad_name(label: str) -> str:
    return "bad_" + label.replace(" ", "_")


@pytest.fixture
def app(tmp_path: Path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for label, corrupt, _ in BAD_SCENES:
        folder = shutil.copytree(static_scenes_dir() / SCENE, scenes / bad_name(label))
        corrupt(folder)
    config = ServeConfig(
        scene=SCENE, port=free_port(), db=tmp_path / "labels.sqlite", scenes_dir=scenes,
        style=ViewStyle(max_points=3000), planner=PlannerDefaults(sample_size=SAMPLE),
        bounds=PlannerBounds(max_sample_size=400),
    )
    app = GraspLabApp(config)
    try:
        yield app
    finally:
        app.close()


def test_opening_each_malformed_scene_is_one_notice_and_nothing_is_lost(app: GraspLabApp) -> None:
    url = f"http://127.0.0.1:{app.port}"
    db = app.config.db
    expected = {bad_name(label): expected_error(text, static_scenes_dir() / SCENE) for label, _, text in BAD_SCENES}
    labeled: dict[str, int] = {}

    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            ada, session = await connect(app, stack, url)
            await sign_in(ada, "ada")
            await ada.wait_until(lambda: session.state.labeler == "ada")
            await ada.update("Next", True)
            await ada.wait_until(lambda: session.state.selected is not None)
            await ada.update("2 Perfect", True)
            await ada.wait_until(lambda: _events(db) == 1)
            with LabelStore(db, create=False) as store:
                labeled.update(store.current_labels(SCENE))
            names = set(app.services.catalog.names())
            assert set(expected) <= names  # the broken folders are offered (they look like scenes)
            for name, text in expected.items():
                n = len(ada.notifications)
                await ada.update("Scene", name)
                await ada.wait_until(lambda n=n: len(ada.notifications) > n)
                bodies = [body for _, body in ada.notifications[n:]]
                assert bodies[0].startswith(text), (name, bodies)
                assert "\n" not in bodies[0] and "Traceback" not in bodies[0]
                assert session.state.scene_name == SCENE and session.state.grasps is not None  # kept its scene
            # the labeler still labels on the scene it kept, and a new client is served
            await ada.update("Next", True)
            await ada.update("0 Bad", True)
            await ada.wait_until(lambda: _events(db) == 2)
            newcomer, newcomer_session = await connect(app, stack, url)
            await newcomer.update("Next", True)
            await newcomer.wait_until(lambda: newcomer_session.state.selected is not None)

    run_async(run)
    with LabelStore(db, create=False) as store:
        current = store.current_labels(SCENE)
        assert [s.name for s in store.scenes()] == [SCENE]  # nothing registered for a broken scene
    assert len(labeled) == 1 and labeled.items() <= current.items() and len(current) == 2
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def _events(db: Path) -> int:
    if not db.exists():
        return 0
    with LabelStore(db, create=False) as store:
        return store.count_events()
