"""The label store's SQLite schema, its version table and the migrations run on open.

Each migration takes the store from version ``v - 1`` to ``v`` and is a tuple of
SQL statements run inside one ``BEGIN IMMEDIATE`` transaction (SQLite DDL is
transactional, so a failed migration leaves the file as it was).

Version history:

- 1: ``scenes``, ``candidates`` and the append-only ``events`` log.
- 2: the ``resume`` table (last selection and filter state per labeler and scene).
- 3: ``scenes.source``, the folder or ``.npz`` a scene was last registered from
  (NULL when unknown), so training finds scenes that are not under a scenes root.
"""

from __future__ import annotations

import sqlite3

# Values a label may take (seed 001 §3.5: 0 = Bad, 1 = Mediocre, 2 = Perfect).
LABEL_VALUES = (0, 1, 2)
# Sources of a label, highest priority first (issue 5: human > sim > auto).
SOURCES = ("human", "sim", "auto")
# Kinds of event in the log: label and clear are actions; undo and redo reverse one.
ACTIONS = ("label", "clear", "undo", "redo")

_V1 = (
    """CREATE TABLE schema_version (
        version INTEGER NOT NULL
    )""",
    "INSERT INTO schema_version (version) VALUES (0)",
    """CREATE TABLE scenes (
        name TEXT PRIMARY KEY,
        content_hash TEXT NOT NULL,
        registered_at REAL NOT NULL
    )""",
    # Geometry to redraw a candidate without re-planning; matrices are JSON nested
    # lists, row-major (FORMATS.md), contacts_world is a JSON (k, 3) list in metres.
    """CREATE TABLE candidates (
        scene TEXT NOT NULL REFERENCES scenes(name),
        key TEXT NOT NULL,
        planner TEXT NOT NULL,
        T_world_grasp TEXT NOT NULL,
        width REAL NOT NULL,
        contacts_world TEXT NOT NULL,
        prefilter INTEGER NOT NULL,
        PRIMARY KEY (scene, key)
    ) WITHOUT ROWID""",
    # The append-only log. `value` is 0/1/2 for a label and NULL otherwise; an undo
    # names the label/clear it reverses, a redo names the undo it reverses.
    """CREATE TABLE events (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        time REAL NOT NULL,
        labeler TEXT NOT NULL,
        session TEXT NOT NULL,
        scene TEXT NOT NULL,
        key TEXT NOT NULL,
        action TEXT NOT NULL CHECK (action IN ('label', 'clear', 'undo', 'redo')),
        value INTEGER CHECK (value IN (0, 1, 2)),
        source TEXT NOT NULL CHECK (source IN ('human', 'sim', 'auto')),
        reverses INTEGER REFERENCES events(id),
        CHECK ((action = 'label') = (value IS NOT NULL)),
        CHECK ((action IN ('undo', 'redo')) = (reverses IS NOT NULL)),
        FOREIGN KEY (scene, key) REFERENCES candidates(scene, key)
    )""",
    "CREATE INDEX events_by_candidate ON events (scene, key, source, id)",
    "CREATE INDEX events_by_labeler ON events (scene, labeler, id)",
    "CREATE INDEX events_by_reverses ON events (reverses) WHERE reverses IS NOT NULL",
    """CREATE TRIGGER events_no_update BEFORE UPDATE ON events
        BEGIN SELECT RAISE(ABORT, 'events are append-only'); END""",
    """CREATE TRIGGER events_no_delete BEFORE DELETE ON events
        BEGIN SELECT RAISE(ABORT, 'events are append-only'); END""",
)

_V2 = (
    """CREATE TABLE resume (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        labeler TEXT NOT NULL,
        scene TEXT NOT NULL REFERENCES scenes(name),
        selected_key TEXT,
        filter_state TEXT NOT NULL,
        saved_at REAL NOT NULL,
        UNIQUE (labeler, scene)
    )""",
)

_V3 = ("ALTER TABLE scenes ADD COLUMN source TEXT",)

# MIGRATIONS[v - 1] takes the schema from version v - 1 to v.
MIGRATIONS: tuple[tuple[str, ...], ...] = (_V1, _V2, _V3)
SCHEMA_VERSION = len(MIGRATIONS)


def read_version(conn: sqlite3.Connection) -> int | None:
    """The schema version of an open store: 0 for an empty database, None if it is not ours.

    Only reads; never writes to the file.
    """
    tables = {row[0] for row in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not tables:
        return 0
    if "schema_version" not in tables:
        return None
    row = conn.execute("SELECT MAX(version) FROM schema_version").fetchone()
    return int(row[0]) if row and row[0] is not None else None


def migrate(conn: sqlite3.Connection, target: int = SCHEMA_VERSION) -> int:
    """Bring an open store (autocommit connection) to ``target``; return the version before.

    Runs in one ``BEGIN IMMEDIATE`` transaction, re-reading the version inside it so
    two processes opening a fresh file at once migrate it only once.
    """
    conn.execute("BEGIN IMMEDIATE")
    try:
        before = read_version(conn)
        if before is None:
            raise sqlite3.DatabaseError("no schema_version table")
        for version in range(before + 1, target + 1):
            for statement in MIGRATIONS[version - 1]:
                conn.execute(statement)
            conn.execute("UPDATE schema_version SET version = ?", (version,))
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    return before
