"""The permission boundary's pieces without a browser: refusals, tokens, value checks,
the catalogue, byte-bounded caches, markdown escaping and a hung worker."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from app import validate
from app.cache import LRU
from app.markup import md_text
from app.permissions import Access, Permission, TokenGate, load_labelers, refusal
from app.services import NotInCatalogue, SceneCatalog
from core.errors import FieldError


def test_refusal_by_permission_and_access() -> None:
    locked, nameless, writer = Access(False, "eve"), Access(True, None), Access(True, "ada")
    for permission in Permission:
        assert refusal(permission, writer, "x") is None
        if permission is not Permission.VIEW:
            assert refusal(permission, locked, "Label") is not None
            assert "Label refused" in str(refusal(permission, locked, "Label"))
    assert refusal(Permission.VIEW, locked, "x") is None
    assert refusal(Permission.LABEL, nameless, "Label") is not None
    assert refusal(Permission.TRAIN, nameless, "Train") is not None
    assert refusal(Permission.SIM, nameless, "Run in sim") is None
    assert refusal(Permission.PLAN, nameless, "Re-plan") is None


def test_token_gate_shared_and_per_labeler() -> None:
    shared = TokenGate("s3cret", None, delay_s=0.0)
    assert shared.required and not shared.per_labeler
    assert shared.check(" s3cret ", None) and shared.check("s3cret", "anyone")
    assert not shared.check("s3cre", None) and not shared.check(None, None) and not shared.check(123, None)
    per = TokenGate(None, {"ann": "a-token", "bob": "b-token"}, delay_s=0.0)
    assert per.required and per.per_labeler
    assert per.check("a-token", "ann") and per.check("b-token", "bob")
    assert not per.check("a-token", "bob")  # nobody writes under another person's name
    assert not per.check("a-token", None) and not per.check("a-token", "mallory")
    open_gate = TokenGate(None, None)
    assert not open_gate.required and not open_gate.check("", None)


def test_wrong_token_is_delayed_and_serialised() -> None:
    gate = TokenGate("s3cret", None, delay_s=0.2)
    started = time.monotonic()
    assert not gate.check("guess", None)
    assert time.monotonic() - started >= 0.2  # the delay is the behaviour under test, not a speed


def test_load_labelers(tmp_path: Path) -> None:
    good = tmp_path / "labelers.json"
    good.write_text(json.dumps({"ann": "a-token", " bob ": "b-token"}))
    assert load_labelers(good) == {"ann": "a-token", "bob": "b-token"}
    for content, field in (("[1]", "labelers"), ("{}", "labelers"), ('{"ann": ""}', "labelers['ann']"),
                           ('{"": "t"}', "labelers"), ("not json", "file")):
        bad = tmp_path / "bad.json"
        bad.write_text(content)
        with pytest.raises(FieldError) as error:
            load_labelers(bad)
        assert str(bad) in str(error.value) and field in str(error.value)
    with pytest.raises(FieldError, match="no such file"):
        load_labelers(tmp_path / "missing.json")


def test_value_checks_refuse_what_the_widget_did_not_offer() -> None:
    assert validate.choice("b", ("a", "b"), "W") == "b"
    for bad in ("c", 1, None, ["a"]):
        with pytest.raises(validate.Rejected, match="W"):
            validate.choice(bad, ("a", "b"), "W")
    assert validate.integer(5, 0, 10, "N") == 5 and validate.integer(5.0, 0, 10, "N") == 5
    for bad in (11, -1, 1e308, math.nan, math.inf, 2.5, "5", True, None):
        with pytest.raises(validate.Rejected, match="N"):
            validate.integer(bad, 0, 10, "N")
    with pytest.raises(validate.Rejected, match=r"0\.\.10"):
        validate.integer(99, 0, 10, "N")
    assert validate.value_range((0.2, 0.4), 0.0, 1.0, "R") == (0.2, 0.4)
    assert validate.value_range([-5, 5], 0.0, 1.0, "R") == (0.0, 1.0)
    for bad in ((0.4, 0.2), (math.nan, 1.0), (0.0, math.inf), (1,), "ab", None, (True, 1.0)):
        with pytest.raises(validate.Rejected, match="R"):
            validate.value_range(bad, 0.0, 1.0, "R")
    assert validate.flag(True, "F") is True
    for bad in (1, "true", None):
        with pytest.raises(validate.Rejected):
            validate.flag(bad, "F")
    assert validate.key_text(" edge:1,2:3,4 ", "Key") == "edge:1,2:3,4"
    for bad in ("", "x" * 1000, 5, "a\nb"):
        with pytest.raises(validate.Rejected):
            validate.key_text(bad, "Key")
    assert validate.index(3, 4, "I") == 3
    for bad in (4, -1, 1.0, "1", None):
        with pytest.raises(validate.Rejected):
            validate.index(bad, 4, "I")


def test_catalogue_refuses_paths_alike_whether_they_exist(tmp_path: Path) -> None:
    from core.scene_io import save_scene
    from tests.utils import box_scene

    save_scene(box_scene(name="box_small"), tmp_path / "box_small")
    outside = tmp_path / "outside"
    save_scene(box_scene(name="outside"), outside / "secret")
    catalog = SceneCatalog(tmp_path, "box_small")
    assert "box_small" in catalog.names() and "single_000" in catalog.names()
    assert catalog.load("box_small").name == "box_small"
    messages = set()
    for name in (str(outside / "secret"), str(tmp_path / "nothing"), "../outside/secret", "/etc/passwd", 5, None,
                 "secret", str(Path(os.__file__))):
        with pytest.raises(NotInCatalogue) as error:
            catalog.load(name)  # type: ignore[arg-type]
        messages.add(str(error.value))
    assert len(messages) == 1 and "outside" not in messages.pop()


def test_lru_is_bounded_by_bytes() -> None:
    cache = LRU(max_bytes=1000)
    for i in range(10):
        cache.put(i, np.zeros(30, dtype=np.float64))  # 240 bytes each
    assert cache.nbytes <= 1000 and len(cache) == 4
    assert cache.get(9) is not None and cache.get(0) is None
    cache.put("huge", np.zeros(1000, dtype=np.float64))  # larger than the bound: not kept
    assert cache.get("huge") is None and cache.nbytes <= 1000
    cache.put(9, np.zeros(10, dtype=np.float64))  # replacing re-weighs
    assert cache.nbytes == 3 * 240 + 80
    counted = LRU(size=2)
    for i in range(3):
        counted.put(i, i)
    assert counted.get(0) is None and counted.get(2) == 2


def test_markdown_escaping_of_file_text() -> None:
    text = md_text('<img src=x onerror="alert(1)"> **bold** [link](http://x) `code`')
    assert "<" not in text and ">" not in text and '"' not in text
    assert "\\*\\*bold\\*\\*" in text and "\\[link\\]" in text and "\\`code\\`" in text
    assert md_text("box_small") == "box\\_small"


def running(pid: int) -> bool:
    """True while process ``pid`` exists and is not a zombie (Linux /proc)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):  # gone before the open, or between open and read
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_a_hung_worker_is_killed_and_replaced(tmp_path: Path) -> None:
    from app.config import PlannerDefaults, ServeConfig
    from app.services import Services
    from tests.app.worker_fns import sleep_then_pid

    services = Services(ServeConfig(scene="single_000", db=tmp_path / "labels.sqlite", planner=PlannerDefaults(100)))
    try:
        first = services.run_in_worker(sleep_then_pid, 0.0, timeout=120.0)
        assert running(first)
        with pytest.raises(TimeoutError, match="replaced"):
            services.run_in_worker(sleep_then_pid, 600.0, timeout=3.0)
        deadline = time.monotonic() + 30.0
        while running(first):
            assert time.monotonic() < deadline, "the hung worker is still running"
            time.sleep(0.2)
        second = services.run_in_worker(sleep_then_pid, 0.0, timeout=120.0)
        assert second != first
    finally:
        services.close()
    assert services.store is not None


def test_each_replay_poses_its_own_robot_model() -> None:
    # ViserUrdf poses the URDF object it is given: a shared one would move under every replay at once.
    from app.replay import robot_urdf
    from sim.trace import HAND_ROBOT_URDF

    first, second = robot_urdf(HAND_ROBOT_URDF), robot_urdf(HAND_ROBOT_URDF)
    assert first is not second
    before = np.array(second.cfg, dtype=float)
    assert before.size >= 1  # the fingers
    first.update_cfg(before + 0.01)
    assert np.allclose(first.cfg, before + 0.01)
    assert np.allclose(second.cfg, before)  # the other client's robot did not move
