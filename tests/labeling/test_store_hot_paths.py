"""The store's hot paths filter in SQL (issue 12 §4): one scene's reads do not grow with the others'.

The oracle is SQLite's own work, counted in virtual-machine steps with a progress handler
(deterministic for a given file, unlike a clock): reading scene A's events, labels or
existence takes the same work whether scene B has 0 or 20,000 events.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path

from labeling.store import LabelStore
from tests.labeling.conftest import make_store

N_OTHER = 4_000  # candidates of the busy scene, each labeled 5 times: 20,000 events


def vm_steps(store: LabelStore, call: Callable[[], object]) -> int:
    """SQLite VM instructions (in units of 100) that ``call`` runs on the store's connection."""
    conn: sqlite3.Connection = store.connection
    counter = [0]

    def tick() -> int:
        counter[0] += 1
        return 0

    conn.set_progress_handler(tick, 100)
    try:
        call()
    finally:
        conn.set_progress_handler(None, 100)
    return counter[0]


def quiet_and_busy(tmp_path: Path) -> LabelStore:
    store = make_store(tmp_path / "labels.sqlite", scenes=("quiet", "busy"), n=N_OTHER)
    for i in range(20):
        store.label("quiet", f"edge:{i}", i % 3, "ann")
    return store


def test_one_scenes_reads_do_not_read_the_other_scenes_events(tmp_path: Path) -> None:
    with quiet_and_busy(tmp_path) as store:
        reads = {
            "events": lambda: store.events(["quiet"]),
            "current_labels": lambda: store.current_labels("quiet"),
            "has_scene": lambda: store.has_scene("quiet"),
            "count_events": lambda: store.count_events("quiet"),
            "progress": lambda: store.progress("quiet"),  # the per-label progress line
        }
        before = {name: vm_steps(store, read) for name, read in reads.items()}
        keys = [f"edge:{i}" for i in range(N_OTHER)]
        for value in (0, 1, 2, 1, 0):
            store.label_many("busy", dict.fromkeys(keys, value), "bob", "human")
        assert store.count_events() == 20 + 5 * N_OTHER
        after = {name: vm_steps(store, read) for name, read in reads.items()}
        for name in reads:
            assert after[name] <= before[name] + 5, (name, before[name], after[name])
        # the unfiltered log does read everything: the counter sees the difference
        assert vm_steps(store, store.events) > 100 * before["events"]


def test_filtered_events_are_the_scenes_events_in_order(tmp_path: Path) -> None:
    with make_store(tmp_path / "labels.sqlite", scenes=("a", "b", "c"), n=6) as store:
        for i in range(6):
            for scene in ("a", "b", "c"):
                store.label(scene, f"edge:{i}", i % 3, "ann")
        store.undo("ann", "b")
        everything = store.events()
        for chosen in (["a"], ["b", "c"], ["c", "a", "a"], [], ["nope"]):
            expected = [e for e in everything if e.scene in set(chosen)]
            assert store.events(chosen) == expected
            assert store.events(iter(chosen)) == expected
        assert store.count_events("b") == 7 and store.count_events("nope") == 0
        assert store.has_scene("a") and not store.has_scene("nope")
