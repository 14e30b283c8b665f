"""The Planner panel's line saying why the plan has its sample size and seed (issue 13 §1)."""

from __future__ import annotations

from app.panels.inspection import typed_settings
from app.view_model import plan_note

SERVER = (10_000, 0)


def test_the_servers_settings() -> None:
    note = plan_note(10_000, 0, SERVER, None, None)
    assert note.startswith("Sample 10,000 · seed 0: the server's settings")
    assert note.endswith("every label shows.")


def test_a_re_plan_from_this_page() -> None:
    assert plan_note(1_000, 3, SERVER, (1_000, 3), "ada").startswith("Sample 1,000 · seed 3: your Re-plan.")


def test_restored_from_where_the_labeler_left_off() -> None:
    note = plan_note(1_000, 3, SERVER, None, "ada")
    assert note.startswith("Sample 1,000 · seed 3: where ada left off (the server starts at 10,000 · seed 0).")
    # a Re-plan this page asked for earlier, then a resume elsewhere: the resume is why
    assert "where ada left off" in plan_note(1_000, 3, SERVER, (2_000, 0), "ada")


def test_not_the_servers_without_a_labeler() -> None:
    assert plan_note(500, 1, SERVER, None, None).startswith("Sample 500 · seed 1: not the server's 10,000 · seed 0.")


def test_typed_settings_read_as_the_server_reads_them() -> None:
    assert typed_settings("1,000", " 3 ") == (1_000, 3)
    assert typed_settings("1e3", "0") == (1_000, 0)
    assert typed_settings("abc", "0") is None
    assert typed_settings("10", "1.5") is None


def test_typed_settings_that_differ_are_echoed() -> None:
    typed = plan_note(10_000, 0, SERVER, None, "ada", typed=(1_000, 3))
    assert typed.startswith("Sample 10,000 · seed 0: the server's settings")
    assert typed.endswith("**Typed: sample 1,000 · seed 3.** Re-plan (or Enter) plans at them.")
    assert plan_note(10_000, 0, SERVER, None, "ada", typed=(10_000, 0)) == plan_note(10_000, 0, SERVER, None, "ada")
