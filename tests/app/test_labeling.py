"""Labeling in real Chromium against a real `grasplab serve` and a real SQLite store."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from labeling.store import LabelStore
from tests.app.browser import free_port, running_server
from tests.app.ui import (
    LOAD_TIMEOUT_MS,
    choose,
    click,
    fill,
    goto,
    input_values,
    poll,
    sign_in,
    submit,
    view_only,
    wait_for_input_value,
)

pytestmark = pytest.mark.browser
SCENE = "single_000"
SAMPLE = "200"
BASE_ARGS = ("--scene", SCENE, "--sample", SAMPLE, "--max-points", "15000")
KEY_RE = re.compile(r"edge:\d+,\d+:\d+,\d+")


def selected_key(page) -> str:
    keys = [v for v in input_values(page) if KEY_RE.fullmatch(v)]
    assert len(keys) == 1, keys
    return keys[0]


def wait_for_new_selection(page, previous: str | None) -> str:
    page.wait_for_function(
        "([re, prev]) => [...document.querySelectorAll('input')].some(i => new RegExp(re).test(i.value) && i.value !== prev)",
        arg=[KEY_RE.pattern + "$", previous or ""], timeout=LOAD_TIMEOUT_MS,
    )
    return selected_key(page)


def ready(page, url: str, labeler: str | None) -> None:
    goto(page, url)
    if labeler is None:
        view_only(page)
    else:
        sign_in(page, labeler)
    page.get_by_text(re.compile(r"showing [\d,]+ of [\d,]+")).first.wait_for(timeout=LOAD_TIMEOUT_MS)


def focus_page(page) -> None:
    """Put keyboard focus on the page body (hotkeys do not fire inside text boxes)."""
    page.evaluate("() => document.activeElement && document.activeElement.blur()")


def press(page, key: str) -> None:
    focus_page(page)
    page.keyboard.press(key)


def wait_events(db: Path, count: int, timeout_s: float = 60.0) -> None:
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with LabelStore(db, create=False) as store:
            if store.count_events() >= count:
                return
        time.sleep(0.2)
    raise AssertionError(f"{db}: expected {count} events")


def test_hotkeys_label_undo_redo_and_resume_after_restart(browser, tmp_path: Path) -> None:
    db = tmp_path / "labels.sqlite"
    port = free_port()
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    try:
        with running_server(*BASE_ARGS, "--db", str(db), port=port) as (url, _):
            ready(page, url, "ada")
            press(page, "n")
            keys = [wait_for_new_selection(page, None)]
            for value in ("2", "0", "1"):
                press(page, value)  # labels, then moves to the next unlabeled candidate
                if value != "1":
                    keys.append(wait_for_new_selection(page, keys[-1]))
            wait_events(db, 3)
            press(page, "Control+z")
            wait_events(db, 4)
            press(page, "Control+z")
            wait_events(db, 5)
            press(page, "Control+Shift+z")
            wait_events(db, 6)
            with LabelStore(db, create=False) as store:
                actions = [(e.action, e.key, e.value) for e in store.events()]
                assert actions[:3] == [("label", keys[0], 2), ("label", keys[1], 0), ("label", keys[2], 1)]
                assert [a[0] for a in actions[3:]] == ["undo", "undo", "redo"]
                assert store.current_labels(SCENE) == {keys[0]: 2, keys[1]: 0}
            wait_for_input_value(page, keys[1])  # undo and redo select the candidate they change
            selection_before = keys[1]
        # Restart the server on the same port: the same browser signs in by itself.
        with running_server(*BASE_ARGS, "--db", str(db), port=port) as (url, _):
            goto(page, url)
            page.get_by_text("labeling as ada").first.wait_for(timeout=LOAD_TIMEOUT_MS)
            wait_for_input_value(page, selection_before)
            press(page, "Control+z")  # undoes the redone label of keys[1] from the previous run
            wait_events(db, 7)
            with LabelStore(db, create=False) as store:
                assert store.current_labels(SCENE) == {keys[0]: 2}
    finally:
        context.close()


def test_read_only_client_is_refused(browser, tmp_path: Path) -> None:
    db = tmp_path / "labels.sqlite"
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    try:
        with running_server(*BASE_ARGS, "--db", str(db), "--labeling-token", "s3cret") as (url, _):
            ready(page, url, "eve")
            page.get_by_text("read-only").first.wait_for(timeout=LOAD_TIMEOUT_MS)
            press(page, "n")
            wait_for_new_selection(page, None)
            press(page, "2")  # the hotkey still reaches the server, which refuses it
            page.get_by_text("Label refused").first.wait_for(timeout=LOAD_TIMEOUT_MS)
            assert page.get_by_role("button", name="2 Perfect").is_disabled()
            with LabelStore(db, create=False) as store:
                assert store.count_events() == 0
            fill(page, "Token", "s3cret")
            submit(page, "Token")
            page.get_by_text("labeling as eve").first.wait_for(timeout=LOAD_TIMEOUT_MS)
            press(page, "2")
            wait_events(db, 1)
    finally:
        context.close()


def test_presenter_is_followed(browser, tmp_path: Path) -> None:
    pages = [browser.new_context(viewport={"width": 1280, "height": 900}).new_page() for _ in range(2)]
    try:
        with running_server(*BASE_ARGS) as (url, _):
            ready(pages[0], url, "presenter")
            ready(pages[1], url, None)
            pages[0].get_by_text("Sharing").first.click()
            pages[0].get_by_label("Present to others").check()
            pages[0].get_by_text("You are presenting").first.wait_for(timeout=LOAD_TIMEOUT_MS)
            pages[1].get_by_text("Sharing").first.click()
            pages[1].get_by_text("Following the presenter").first.wait_for(timeout=LOAD_TIMEOUT_MS)
            previous = None
            for _ in range(2):  # each selection of the presenter reaches the follower
                click(pages[0], "Next")
                previous = wait_for_new_selection(pages[0], previous)
                wait_for_input_value(pages[1], previous)
    finally:
        for page in pages:
            page.context.close()


def test_two_labelers_at_once_keep_their_own_undo(browser, tmp_path: Path) -> None:
    db = tmp_path / "labels.sqlite"
    pages = [browser.new_context(viewport={"width": 1280, "height": 900}).new_page() for _ in range(2)]
    try:
        with running_server(*BASE_ARGS, "--db", str(db)) as (url, _):
            ready(pages[0], url, "ann")
            ready(pages[1], url, "bob")
            press(pages[0], "n")
            press(pages[1], "p")
            key_a = wait_for_new_selection(pages[0], None)
            key_b = wait_for_new_selection(pages[1], None)
            assert key_a != key_b
            press(pages[0], "2")
            press(pages[1], "0")
            wait_events(db, 2)
            press(pages[0], "Control+z")  # ann undoes her label only
            wait_events(db, 3)
            with LabelStore(db, create=False) as store:
                events = store.events()
                assert {(e.labeler, e.action) for e in events} == {("ann", "label"), ("bob", "label"), ("ann", "undo")}
                assert store.current_labels(SCENE) == {key_b: 0}
    finally:
        for page in pages:
            page.context.close()


def seed_store_with_rule_labels(db: Path, scenes: tuple[str, ...], sample: int) -> None:
    """Label every candidate of ``scenes`` by the documented segmentation rule, as the app plans them."""
    import dataclasses

    from core.planners.edge_pairs import PlannerConfig, plan
    from core.scene_io import load_any, resolve_scene, scene_content_hash
    from labeling.rules import segmentation_labels

    config = PlannerConfig()
    config = dataclasses.replace(config, candidates=dataclasses.replace(config.candidates, sample_size=sample))
    with LabelStore(db) as store:
        for name in scenes:
            scene = load_any(name)
            grasps = plan(scene, config, seed=0)
            store.register_scene(name, scene_content_hash(resolve_scene(name)))
            store.add_candidates(name, grasps.planner, grasps)
            labels = segmentation_labels(scene, grasps, config.gripper)
            store.label_many(name, dict(zip(grasps.keys.tolist(), labels.tolist())), "rule", "human")


def test_train_button_shows_table_and_rescores(page, tmp_path: Path) -> None:
    db = tmp_path / "labels.sqlite"
    seed_store_with_rule_labels(db, ("single_000", "single_001", "packed_000"), int(SAMPLE))
    with running_server(*BASE_ARGS, "--db", str(db)) as (url, _):
        ready(page, url, "trainer")
        legend = page.get_by_text(re.compile(r"score · min"))
        before = legend.first.inner_text(timeout=LOAD_TIMEOUT_MS)
        page.get_by_text("Training", exact=True).first.click()
        choose(page, "Save", "pointwise")  # the user's pick (the best held-out here is the heuristic, the default ranker)
        click(page, "Train")
        page.get_by_text(re.compile(r"NDCG@10 leave-one-scene-out")).first.wait_for(timeout=4 * LOAD_TIMEOUT_MS)
        page.get_by_text(re.compile(r"saved pointwise \(your pick; the best held-out is")).first.wait_for(
            timeout=LOAD_TIMEOUT_MS
        )
        for ranker in ("ndcg", "pairwise", "pointwise", "heuristic"):
            page.get_by_role("cell", name=ranker, exact=True).first.wait_for(timeout=LOAD_TIMEOUT_MS)
        # the legend's min and max change once the new model scores
        assert poll(page, lambda: legend.first.inner_text() != before), before
    assert (tmp_path / "labels.model.json").is_file()
    assert json.loads((tmp_path / "labels.model.json").read_text())["ranker"] == "pointwise"


def crafted_label(url: str) -> None:
    """Sign in, select and press "2 Perfect" by sending raw websocket messages."""
    from tests.app.raw_client import RawViserClient, run_async

    async def run() -> None:
        async with RawViserClient(url) as client:
            await client.collect(8.0)
            await client.update("Your name", "mallory")
            await client.update("Start labeling", True)
            await client.collect(1.0)
            await client.update("Next", True)
            await client.collect(2.0)
            await client.update("2 Perfect", True)
            await client.collect(3.0)

    run_async(run)


@pytest.mark.parametrize("token", [None, "s3cret"])
def test_crafted_websocket_label_is_refused_when_read_only(tmp_path: Path, token: str | None) -> None:
    db = tmp_path / "labels.sqlite"
    args = (*BASE_ARGS, "--db", str(db), *(("--labeling-token", token) if token else ()))
    with running_server(*args) as (url, process):
        crafted_label(url)
        assert process.poll() is None
    with LabelStore(db, create=False) as store:
        # Without a token the same messages label (the control); with one they are refused.
        assert store.count_events() == (1 if token is None else 0)
