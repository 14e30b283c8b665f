"""The permission boundary against crafted websocket messages (a real in-process server, a
bare viser client): every intent that writes or costs is refused for a read-only client,
values outside what a widget offered are refused, and a fuzzer cannot break the server."""

from __future__ import annotations

import math
import random
import sqlite3
import time
from pathlib import Path

import pytest

from app.config import PlannerBounds, PlannerDefaults, ServeConfig
from app.panels.inspection import number_text
from app.scene_view import ViewStyle
from app.server import GraspLabApp
from labeling.store import LabelStore
from tests.app.browser import free_port
from tests.app.raw_client import RawViserClient, connect, run_async

SCENE = "single_000"
TOKEN = "s3cret"
SAMPLE = 100
OFF_DEFAULT_SAMPLE = 300
FUZZ_SECONDS = 15.0  # per run, both clients at once
FUZZ_RATE_HZ = 150.0  # messages a second from each fuzzing client
GLYPHS = "/candidates/glyphs"
# How a browser sends each intent that writes or costs (issue 12 §2): (kind, label, value).
WRITE_ACTIONS = (
    ("update", "Sample size", OFF_DEFAULT_SAMPLE), ("update", "Re-plan", True),
    ("update", "2 Perfect", True), ("trigger", "Label 2 (perfect)", None),
    ("update", "Clear", True), ("trigger", "Clear label", None),
    ("update", "Undo", True), ("trigger", "Undo", None),
    ("update", "Redo", True), ("trigger", "Redo", None),
    ("update", "Mark prefiltered as bad", True),
    ("update", "Train", True),
    ("update", "Run in sim", True), ("trigger", "Run in sim", None),
    ("update", "Present to others", True),
    ("update", "Adjust on", "hand camera"),  # the hand camera runs in a sim worker (seed 004)
)


@pytest.fixture
def app(tmp_path: Path):
    config = ServeConfig(
        scene=SCENE, port=free_port(), db=tmp_path / "labels.sqlite", style=ViewStyle(max_points=3000),
        planner=PlannerDefaults(sample_size=SAMPLE), bounds=PlannerBounds(max_sample_size=400),
        labeling_token=TOKEN,
    )
    app = GraspLabApp(config)
    try:
        yield app
    finally:
        app.close()




async def sign_in(client: RawViserClient, name: str, token: str | None = None) -> None:
    await client.update("Your name", name)
    if token is not None:
        await client.update("Labeling token", token)
    await client.update("Start labeling", True)


async def connect_unlocked(app: GraspLabApp, stack, name: str) -> tuple[RawViserClient, object]:
    """A raw client signed in as ``name`` with the labeling token, and its session."""
    client, session = await connect(app, stack)
    await sign_in(client, name, TOKEN)
    await client.wait_until(lambda: session.state.unlocked)
    return client, session


async def unlock(client: RawViserClient, session) -> None:
    await client.update("Token", TOKEN)
    await client.submit_form("Unlock")
    await client.wait_until(lambda: session.state.unlocked)


async def send_action(client: RawViserClient, kind: str, label: str, value: object) -> None:
    if kind == "trigger":
        await client.trigger(label)
    else:
        await client.update(label, value)


def store_rows(db: Path) -> tuple[int, list[str]]:
    with LabelStore(db, create=False) as store:
        return store.count_events(), [s.name for s in store.scenes()]


def test_every_write_intent_is_refused_read_only_and_allowed_unlocked(app: GraspLabApp) -> None:
    url = f"http://127.0.0.1:{app.port}"
    db = app.config.db
    plan_key = (SCENE, OFF_DEFAULT_SAMPLE, 0)

    async def run() -> None:
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            eve, eve_session = await connect(app, stack, url)
            await sign_in(eve, "eve")
            await eve.wait_until(lambda: eve_session.state.labeler == "eve")
            await eve.update("Next", True)
            await eve.wait_until(lambda: eve_session.state.selected is not None)
            for kind, label, value in WRITE_ACTIONS:
                await send_action(eve, kind, label, value)
            await eve.wait_until(lambda: sum("refused" in body for _, body in eve.notifications) >= 14 and any(
                body.startswith("Adjust on the hand camera refused") for _, body in eve.notifications))  # the last
            await eve.collect(2.0)
            assert store_rows(db) == (0, [])  # no label, no registration, no resume: nothing written
            assert app.hub.presenter is None
            assert app.services._plans.get(plan_key) is None  # no planner run off the defaults
            assert app.services._backend is None  # no simulation started (nor a hand camera view)
            assert eve_session.state.adjust_view == "scene cloud"
            assert any(body.startswith("Adjust on the hand camera refused") for _, body in eve.notifications)
            assert not (db.parent / "labels.model.json").exists()

            ada, ada_session = await connect(app, stack, url)  # the positive control
            await unlock(ada, ada_session)
            await sign_in(ada, "ada")
            await ada.wait_until(lambda: ada_session.state.labeler == "ada")
            await ada.update("Next", True)
            await ada.wait_until(lambda: ada_session.state.selected is not None)
            await ada.update("2 Perfect", True)
            await ada.wait_until(lambda: store_rows(db)[0] == 1)
            await ada.update("Present to others", True)
            await ada.wait_until(lambda: app.hub.presenter == ada_session.client_id)
            await ada.update("Sample size", OFF_DEFAULT_SAMPLE)
            await ada.update("Re-plan", True)
            await ada.wait_until(lambda: app.services._plans.get(plan_key) is not None)
            with LabelStore(db, create=False) as store:
                assert [(e.labeler, e.action, e.value) for e in store.events()] == [("ada", "label", 2)]

    run_async(run)


def test_values_outside_the_offer_are_refused_and_state_kept(app: GraspLabApp, tmp_path: Path) -> None:
    url = f"http://127.0.0.1:{app.port}"
    outside = tmp_path / "elsewhere"

    async def run() -> None:
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack, url)
            state = session.state
            n = len(client.notifications)
            # Each refused value gets its notice before the next is typed: typed planner values are
            # checked (with a notice) when Re-plan applies them (issue 13 §5), so a Re-plan waits
            # for the notice of the one before it, as a person reading the notices would.
            notices = n
            for label, value in (
                ("Scene", str(outside)), ("Scene", "/etc"), ("Scene", "../single_001"), ("Sample size", 10**9),
                ("Re-plan", True), ("Sample size", 1), ("Re-plan", True), ("Seed", -1), ("Re-plan", True),
                ("Colour by", "nonsense"), ("Show", "everything"),
                ("Top N (0 = all)", 10**6), ("Order", "random"), ("Hole fill", "magic"), ("Speed", "100x"),
            ):
                await client.update(label, value)
                if label not in ("Sample size", "Seed"):  # typed boxes: their notice comes with Re-plan
                    notices += 1
                    await client.wait_until(lambda want=notices: len(client.notifications) >= want)
            await client.collect(1.0)
            assert (state.scene_name, state.sample_size, state.seed, state.color_by) == (SCENE, SAMPLE, 0, "score")
            assert (state.filters.labels, state.filters.top_n, state.order, state.speed) == ("all", 0, "score", "1x")
            assert state.depth_view.fill == "far"
            bodies = [body for _, body in client.notifications[n:]]
            scene_errors = {b for b in bodies if b.startswith("Scene")}
            assert len(scene_errors) == 1 and str(tmp_path) not in scene_errors.pop()  # one text, no path
            assert any("1..400" in b or "10..400" in b for b in bodies)
            # The widgets show the state again, not the refused values.
            assert client.values[client.components["Colour by"]] == "score"
            assert client.values[client.components["Sample size"]] == str(SAMPLE)

    run_async(run)


def test_a_typed_seed_survives_a_refusal_elsewhere_until_re_plan(app: GraspLabApp) -> None:
    """A refused value re-renders every control; the Seed typed before it is kept (box and echo),
    and Re-plan then plans at it (the refusal used to reset the box, and Re-plan ran at seed 0)."""

    async def run() -> None:
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect_unlocked(app, stack, "eve")
            await client.update("Seed", "3")
            await client.wait_until(lambda: session.state.typed_planner == (str(SAMPLE), "3"))
            n = len(client.notifications)
            await client.update("Colour by", "nonsense")  # refused: a notice, and every control re-rendered
            await client.wait_until(lambda: len(client.notifications) > n and session.idle())
            assert session.inspection.gui.gui_seed.value == "3"
            assert "**Typed: sample 100 · seed 3.**" in session.inspection.gui.gui_plan_note.content
            await client.update("Re-plan", True)
            note = session.inspection.gui.gui_plan_note
            await client.wait_until(lambda: "Sample 100 · seed 3: your Re-plan." in note.content)  # the plan is in
            assert session.state.seed == 3 and session.state.typed_planner is None and "Typed" not in note.content

    run_async(run)


def test_a_typed_range_min_survives_a_refusal_elsewhere_until_enter(app: GraspLabApp) -> None:
    """Range min typed (no Enter yet), then a refused value re-renders the filters: the box keeps the
    typing; Enter applies it, and the boxes then show the thumbs' values again. The max box, sent back
    as shown ("0.0632" for a max of 0.0631974), keeps the exact max instead of being refused."""

    async def run() -> None:
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack)
            await client.update("Range on", "dist_3d_euclidean")
            await client.wait_until(lambda: session.state.filters.range_feature == "dist_3d_euclidean" and session.idle())
            lo, hi = session.inspection.gui.gui_range.min, session.inspection.gui.gui_range.max
            typed = f"{(lo + hi) / 2:.4f}"
            assert float(number_text(hi)) > hi  # the premise: the max box shows a number past the bound
            box = session.inspection.gui.gui_range_lo
            await client.update("Range min", typed)
            await client.wait_until(lambda: session.state.typed_range is not None and session.idle())
            n = len(client.notifications)
            await client.update("Colour by", "nonsense")  # refused: a notice, and every control re-rendered
            await client.wait_until(lambda: len(client.notifications) > n and session.idle())
            assert box.value == typed and session.state.filters.range_lo == lo
            await client.send({"type": "GuiFormSubmitMessage", "uuid": box._impl.parent_container_id})  # Enter
            await client.wait_until(lambda: session.state.filters.range_lo == float(typed) and session.idle())
            assert session.state.typed_range is None and box.value == number_text(float(typed))
            assert session.state.filters.range_hi == hi  # the max box, sent back as shown, kept its exact value

    run_async(run)


def test_with_per_labeler_tokens_nobody_labels_or_undoes_under_another_name(tmp_path: Path) -> None:
    config = ServeConfig(
        scene=SCENE, port=free_port(), db=tmp_path / "labels.sqlite", style=ViewStyle(max_points=3000),
        planner=PlannerDefaults(sample_size=SAMPLE), bounds=PlannerBounds(max_sample_size=400),
        labelers={"ann": "a-token", "bob": "b-token"},  # serve --labelers FILE
    )
    app = GraspLabApp(config)
    url = f"http://127.0.0.1:{app.port}"

    def events() -> list[tuple[str, str, int | None]]:
        with LabelStore(config.db, create=False) as store:
            return [(e.labeler, e.action, e.value) for e in store.events()]

    async def run() -> None:
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            bob, bob_session = await connect(app, stack, url)
            await sign_in(bob, "bob", "b-token")
            await bob.wait_until(lambda: bob_session.state.labeler == "bob" and bob_session.state.unlocked)
            await bob.update("Next", True)
            await bob.wait_until(lambda: bob_session.state.selected is not None)
            await bob.update("2 Perfect", True)
            await bob.wait_until(lambda: config.db.exists() and len(events()) == 1)

            ann, ann_session = await connect(app, stack, url)
            await sign_in(ann, "bob", "a-token")  # her own token under bob's name
            await ann.wait_until(lambda: ann_session.state.labeler == "bob" and any(
                title.startswith("Wrong token") or body.startswith("Wrong token") for title, body in ann.notifications))
            assert not ann_session.state.unlocked
            await ann.update("Next", True)
            await ann.wait_until(lambda: ann_session.state.selected is not None)
            for kind, label, value in (("update", "Undo", True), ("trigger", "Undo", None), ("update", "Clear", True),
                                       ("update", "0 Bad", True)):
                await send_action(ann, kind, label, value)
            await ann.wait_until(lambda: sum("refused" in body for _, body in ann.notifications) >= 4)
            await ann.collect(1.0)
            assert events() == [("bob", "label", 2)]  # bob's history is untouched
            assert bob_session.state.unlocked  # and bob is still signed in with his own token

    try:
        run_async(run)
    finally:
        app.close()


# ---------------------------------------------------------------- fuzzing

BOUNDARY_VALUES = (
    None, True, False, 0, -1, 1, 2, 3, 255, 2**31, 2**63 - 1, -(2**63), 1e308, -1e308, math.nan, math.inf,
    -math.inf, 0.5, -0.0, "", "0", "abc", "x" * 5000, "../../etc/passwd", "/etc", "/tmp", "single_001",
    "<img src=x onerror=alert(1)>", "**bold**", [], [1], [0.2, 0.4], [0.4, 0.2], [math.nan, 1.0], [1, 2, 3],
    ["a", "b"], {"a": 1}, b"\x00\xff",
)


def fuzz_value(rng: random.Random, offered: object) -> object:
    if rng.random() < 0.2 and isinstance(offered, str | int | float | bool | list):
        return offered  # sometimes the value the widget shows (so state changes happen too)
    return rng.choice(BOUNDARY_VALUES)


async def fuzz(client: RawViserClient, rng: random.Random, seconds: float, skip: set[str]) -> int:
    """Send random and boundary values to every handle for ``seconds``; returns messages sent."""
    sent = 0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        roll = rng.random()
        uuids = [u for u, label in client.labels.items() if label not in skip]
        if roll < 0.70 and uuids:
            uuid = rng.choice(uuids)
            message = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": fuzz_value(rng, client.values.get(uuid))}}
        elif roll < 0.85 and client.commands:
            message = {"type": "CommandTriggerMessage", "uuid": rng.choice(list(client.commands.values()))}
        elif roll < 0.93:
            index = rng.choice((None, -1, 0, 1, 5, 99, 10**9, 2**63 - 1))
            message = {
                "type": "SceneNodeClickMessage", "name": rng.choice((GLYPHS, "/scene/cloud", "/nope")),
                "instance_index": index, "ray_origin": (0.0, 0.0, 1.0), "ray_direction": (0.0, 0.0, -1.0),
                "screen_pos": (0.5, 0.5), "modifier": None,
            }
        elif roll < 0.97:
            message = {"type": "GuiUpdateMessage", "uuid": f"no-such-{rng.randrange(10**6)}", "updates": {"value": 1}}
        else:
            uuid = rng.choice(uuids) if uuids else "x"
            message = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {rng.choice(("label", "nope", "options")): 1}}
        try:
            await client.send(message)
        except Exception:
            return sent  # the server may close a connection that sent garbage: that is allowed
        sent += 1
        await client.collect(1.0 / FUZZ_RATE_HZ)
    return sent


# A client that leaves mid-job gets that job's last drawing queued on its closed connection: viser warns.
@pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
def test_fuzzing_every_handle_leaves_the_server_up_and_the_store_sound(app: GraspLabApp) -> None:
    url = f"http://127.0.0.1:{app.port}"
    db = app.config.db
    sent: list[int] = []

    async def run() -> None:
        import asyncio
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            locked, locked_session = await connect(app, stack, url)
            writer, writer_session = await connect(app, stack, url)
            await unlock(writer, writer_session)
            await sign_in(writer, "ada")
            await writer.wait_until(lambda: writer_session.state.labeler == "ada")
            await sign_in(locked, "eve")
            writer_id = writer_session.session_id
            # The writer keeps its token: its token box and sign-in are left alone.
            writer_skip = {"Token", "Unlock", "Your name", "Start labeling", "Switch labeler"}
            counts = await asyncio.gather(
                fuzz(locked, random.Random(1), FUZZ_SECONDS, set()),
                fuzz(writer, random.Random(2), FUZZ_SECONDS, writer_skip),
            )
            sent.extend(counts)
            assert writer_session.state.unlocked and not locked_session.state.unlocked
            # A normal client is still served: it gets its scene planned and can select.
            normal, normal_session = await connect(app, stack, url)
            await normal.update("Next", True)
            await normal.wait_until(lambda: normal_session.state.selected is not None)
            with LabelStore(db, create=False) as store:
                sessions = {e.session for e in store.events()}
            assert all(s.startswith(writer_id) for s in sessions), sessions  # no read-only write

    run_async(run)
    assert min(sent) > 100, sent
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_a_client_that_becomes_read_only_cannot_keep_using_the_hand_camera(app: GraspLabApp) -> None:
    """Unlocked, choose the hand camera; locked again by a wrong token, Adjust runs on the scene cloud."""

    async def run() -> None:
        import contextlib

        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect_unlocked(app, stack, "eve")
            await client.update("Adjust on", "hand camera")
            await client.wait_until(lambda: session.state.adjust_view == "hand camera")
            await client.update("Token", "wrong")  # the Unlock form: a wrong token locks again
            await client.update("Unlock", True)
            await client.wait_until(lambda: not session.state.unlocked)
            await client.update("Adjust", "local")
            await client.wait_until(lambda: any("needs labeling access" in body for _, body in client.notifications))
            await client.wait_until(lambda: session.state.adjusted is not None)
            assert session.state.adjust_view == "scene cloud" and session.state.adjusted.view == "scene cloud"
            assert app.services._backend is None  # no sim worker ran the hand camera

    run_async(run)
