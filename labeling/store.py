"""The label store: one SQLite file holding scenes, candidates and an append-only event log.

A candidate's current label is a fold over its events; nothing is overwritten in
place. Undo and redo are events too, so their history survives a restart:

- an *action* is a ``label`` or ``clear`` event;
- an ``undo`` event names the action it reverses, a ``redo`` names the undo it reverses;
- an action is *active* unless some undo of it has not itself been redone;
- the value of a (candidate, source) channel is the value of its latest active action
  (``clear`` gives no value);
- a candidate's effective label is the value of its highest-priority channel with a
  value: ``human`` > ``sim`` > ``auto`` (issue 5).

Per (labeler, scene) this is exactly an editor's two stacks: undo reverses that
labeler's latest active action in the scene; redo reverses the latest undo made since
that labeler's last action and not yet redone, so a new label discards the redo branch.

Durability: the file is in WAL mode with ``synchronous=FULL`` by default, so a label
call that has returned survives a process kill *and* a power cut. ``synchronous=
"NORMAL"`` survives a process kill (the SIGKILL test) but may lose the last commits
on power loss; on the development machine FULL costs ~0.25 ms per label, well under
the 2 ms budget, so it is the default (see benchmarks/bench_labels.py).
"""

from __future__ import annotations

import json
import logging
import operator
import os
import sqlite3
import threading
import time
import uuid
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from labeling.errors import LabelStoreError, LabelValueError, SchemaVersionError
from labeling.schema import LABEL_VALUES, SCHEMA_VERSION, SOURCES, migrate, read_version

if TYPE_CHECKING:
    from core.scene_io import SceneIdentity

logger = logging.getLogger(__name__)

DEFAULT_STORE = "labels.sqlite"  # issue 5: the default store, in the current directory
BUSY_TIMEOUT_MS = 30_000  # how long a writer waits for another process's transaction
SQLITE_HEADER = b"SQLite format 3\x00"  # first 16 bytes of every SQLite 3 database file
SYNCHRONOUS_MODES = ("FULL", "NORMAL")
DEFAULT_SYNCHRONOUS = "FULL"
SESSION_ID_LENGTH = 12  # hex digits of a random session id (48 bits)
SOURCE_RANK = {source: rank for rank, source in enumerate(SOURCES)}  # 0 = highest priority
AUTO_LABELER = "auto"
_SQL_CHUNK = 500  # keys per IN (...) query, below SQLite's variable limit
AUTO_BAD_VALUE = 0  # seed 001 §3.6.1: prefilter rejects "could be classified as failures"


def _prefilter_bad_codes() -> tuple[int, ...]:
    """Prefilter codes written as ``auto`` 0 labels: too narrow, too low, colliding (§3.6.1)."""
    try:
        from core.grasps import Prefilter
    except ImportError:  # core/grasps.py not there yet: its agreed integer codes
        return (1, 2, 3)
    return (int(Prefilter.TOO_NARROW), int(Prefilter.TOO_LOW), int(Prefilter.COLLIDING))


# An action is undone when some undo of it has not been redone.
_UNDONE = """EXISTS (
    SELECT 1 FROM events u WHERE u.reverses = e.id AND u.action = 'undo'
    AND NOT EXISTS (SELECT 1 FROM events r WHERE r.reverses = u.id AND r.action = 'redo'))"""

# Latest active action per (key, source) of one scene. SQLite takes the bare columns
# from the row holding MAX(id).
_CHANNELS_SQL = f"""
SELECT e.key, e.source, e.value, e.labeler, MAX(e.id) FROM events e
WHERE e.scene = ? AND e.action IN ('label', 'clear') AND NOT {_UNDONE}
GROUP BY e.key, e.source"""

_CHANNELS_OF_KEY_SQL = f"""
SELECT e.key, e.source, e.value, e.labeler, MAX(e.id) FROM events e
WHERE e.scene = ? AND e.key = ? AND e.action IN ('label', 'clear') AND NOT {_UNDONE}
GROUP BY e.source"""

_UNDO_TARGET_SQL = f"""
SELECT e.id, e.key, e.source FROM events e
WHERE e.scene = ? AND e.labeler = ? AND e.action IN ('label', 'clear') AND NOT {_UNDONE}
ORDER BY e.id DESC LIMIT 1"""

_REDO_TARGET_SQL = """
SELECT u.id, u.key, u.source FROM events u
WHERE u.scene = ? AND u.labeler = ? AND u.action = 'undo' AND u.id > ?
AND NOT EXISTS (SELECT 1 FROM events r WHERE r.reverses = u.id AND r.action = 'redo')
ORDER BY u.id DESC LIMIT 1"""

_LAST_ACTION_SQL = """
SELECT MAX(id) FROM events
WHERE scene = ? AND labeler = ? AND action IN ('label', 'clear')"""

_EVENT_COLUMNS = "id, time, labeler, session, scene, key, action, value, source, reverses"


@dataclass(frozen=True)
class LabelEvent:
    """One row of the append-only log.

    ``value`` is 0/1/2 for a ``label`` event and None otherwise; ``reverses`` is the
    id of the action an ``undo`` reverses, or of the undo a ``redo`` reverses.
    ``time`` is seconds since the epoch (informational: order is by ``id``).
    """

    id: int
    time: float
    labeler: str
    session: str
    scene: str
    key: str
    action: str
    value: int | None
    source: str
    reverses: int | None

    def to_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in _EVENT_COLUMNS.split(", ")}


class LabelRecord(NamedTuple):
    """A candidate's effective label: its value, the source it came from and who wrote it."""

    value: int
    source: str
    labeler: str


@dataclass(frozen=True)
class Progress:
    """Labeling progress of one scene.

    ``total`` is the number of candidates registered for the scene; ``by_class`` counts
    effective labels per value 0/1/2 and ``by_source`` per winning source.
    """

    scene: str
    total: int
    labeled: int
    by_class: dict[int, int]
    by_source: dict[str, int]

    @property
    def fraction(self) -> float:
        """Labeled / total, 0 for a scene without candidates."""
        return self.labeled / self.total if self.total else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "total": self.total,
            "labeled": self.labeled,
            "by_class": {str(k): v for k, v in self.by_class.items()},
            "by_source": dict(self.by_source),
        }


@dataclass(frozen=True)
class ResumeState:
    """Where a labeler left off in a scene: the selected candidate and the filter state."""

    labeler: str
    scene: str
    selected_key: str | None
    filter_state: dict[str, Any] = field(default_factory=dict)
    saved_at: float = 0.0


@dataclass(frozen=True)
class SceneRecord:
    """A registered scene: its name, content hash (core.scene_io.SceneIdentity), candidate count.

    ``source`` is the folder or ``.npz`` it was last registered from, None when unknown.
    """

    name: str
    content_hash: str
    n_candidates: int
    source: str | None = None


@dataclass(frozen=True)
class StoredCandidates:
    """The geometry stored for a scene's candidates, enough to redraw them.

    keys : (N,) str
    planner : (N,) str
    T_world_grasp : (N, 4, 4) float64, metres
    width : (N,) float64, metres
    contacts_world : (N, k, 3) float64, metres
    prefilter : (N,) int64 prefilter codes (core.grasps.Prefilter)
    """

    scene: str
    keys: npt.NDArray[np.str_]
    planner: npt.NDArray[np.str_]
    T_world_grasp: npt.NDArray[np.float64]
    width: npt.NDArray[np.float64]
    contacts_world: npt.NDArray[np.float64]
    prefilter: npt.NDArray[np.int64]


def check_value(value: object, where: str = "") -> int:
    """Return ``value`` as a label int, or raise LabelValueError (0, 1 or 2; bools refused).

    ``where`` (e.g. the store path) prefixes the message.
    """
    prefix = f"{where}: " if where else ""
    expected = f"{prefix}value: expected one of {list(LABEL_VALUES)}, got {value!r}"
    if isinstance(value, bool | np.bool_):
        raise LabelValueError(expected)
    try:
        number = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise LabelValueError(expected) from None
    if number not in LABEL_VALUES:
        raise LabelValueError(expected)
    return number


def check_source(source: object, where: str = "") -> str:
    """Return ``source`` if it is a known label source, else raise LabelValueError."""
    if source not in SOURCES:
        prefix = f"{where}: " if where else ""
        raise LabelValueError(f"{prefix}source: expected one of {list(SOURCES)}, got {source!r}")
    return str(source)


def _check_name(field_name: str, value: object) -> str:
    if not isinstance(value, str) or not value.strip():
        raise LabelValueError(f"{field_name}: expected a non-empty string, got {value!r}")
    return value


def _check_file(path: Path, create: bool) -> None:
    """Refuse, without touching anything, a path the store cannot safely open."""
    if path.is_dir():
        raise LabelStoreError(f"{path}: is a directory; expected a label store file")
    directory = path.parent if str(path.parent) else Path(".")
    if path.exists():
        with path.open("rb") as handle:
            header = handle.read(len(SQLITE_HEADER))
        if header and header != SQLITE_HEADER:
            raise LabelStoreError(f"{path}: not an SQLite file (header {header[:8]!r}); expected a label store")
        if not os.access(path, os.R_OK | os.W_OK):
            raise LabelStoreError(f"{path}: file is not readable and writable")
    elif not create:
        raise LabelStoreError(f"{path}: no label store at this path")
    if not directory.is_dir():
        raise LabelStoreError(f"{path}: directory {directory} does not exist")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise LabelStoreError(
            f"{path}: directory {directory} is read-only; the store writes its file and "
            "journal there, so choose a writable --db path"
        )


def _connect(path: Path, synchronous: str) -> sqlite3.Connection:
    """Open and migrate the store; a newer or foreign file is refused before any write."""
    conn = sqlite3.connect(
        str(path), isolation_level=None, check_same_thread=False, timeout=BUSY_TIMEOUT_MS / 1000
    )
    try:
        conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
        version = read_version(conn)
        if version is None:
            raise LabelStoreError(f"{path}: schema_version: an SQLite file, but not a GraspLab label store")
        if version > SCHEMA_VERSION:
            raise SchemaVersionError(
                f"{path}: schema_version: the store has version {version}, this GraspLab knows "
                f"up to {SCHEMA_VERSION}; upgrade GraspLab to open it"
            )
        mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
        if str(mode).lower() != "wal":
            raise LabelStoreError(f"{path}: journal_mode: expected wal, SQLite gave {mode}")
        conn.execute(f"PRAGMA synchronous = {synchronous}")
        conn.execute("PRAGMA foreign_keys = ON")
        if version < SCHEMA_VERSION:
            before = migrate(conn)
            if before != version:
                logger.info("%s: migrated from schema %d by another process", path, version)
    except sqlite3.DatabaseError as exc:
        conn.close()
        raise LabelStoreError(f"{path}: cannot open as a label store: {exc}") from None
    except BaseException:
        conn.close()
        raise
    return conn


def _as_array(grasps: object, name: str, shape_tail: tuple[int, ...], n: int | None) -> np.ndarray:
    try:
        array = np.asarray(getattr(grasps, name))
    except AttributeError:
        raise LabelValueError(f"grasps.{name}: missing; expected a GraspSet-like record") from None
    ndim = 1 + len(shape_tail)
    ok = array.ndim == ndim and all(t < 0 or a == t for a, t in zip(array.shape[1:], shape_tail))
    if not ok or (n is not None and len(array) != n):
        want = ", ".join(["N", *(("k" if t < 0 else str(t)) for t in shape_tail)])
        raise LabelValueError(f"grasps.{name}: expected shape ({want}), got {array.shape}")
    return array


class LabelStore:
    """An SQLite label store (one file, WAL mode) shared by the app, the CLI and batch jobs.

    Thread-safe: one connection guarded by a lock; several processes may open the
    same file at once (writers wait up to ``BUSY_TIMEOUT_MS``).

    Parameters
    ----------
    path : str or Path
      The store file; created with the current schema when missing (if ``create``).
    create : bool
      Create a missing file; False raises LabelStoreError instead.
    synchronous : "FULL" or "NORMAL"
      SQLite's ``synchronous`` setting; see the module docstring.
    session : str or None
      Session id written with every event of this store object; a fresh one if None.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] = DEFAULT_STORE,
        *,
        create: bool = True,
        synchronous: str = DEFAULT_SYNCHRONOUS,
        session: str | None = None,
    ) -> None:
        if synchronous not in SYNCHRONOUS_MODES:
            raise ValueError(f"synchronous: expected one of {SYNCHRONOUS_MODES}, got {synchronous!r}")
        self.path = Path(path)
        self.session = session if session is not None else uuid.uuid4().hex[:SESSION_ID_LENGTH]
        _check_file(self.path, create)
        self._lock = threading.RLock()
        self._conn: sqlite3.Connection | None = _connect(self.path, synchronous)

    # ------------------------------------------------------------------ lifecycle

    def close(self) -> None:
        """Close the connection (idempotent)."""
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    def __enter__(self) -> LabelStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"LabelStore({str(self.path)!r})"

    @property
    def connection(self) -> sqlite3.Connection:
        """The open connection (for read-only inspection such as PRAGMA integrity_check)."""
        if self._conn is None:
            raise LabelStoreError(f"{self.path}: the store is closed")
        return self._conn

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction; BEGIN IMMEDIATE takes the write lock up front, so the
        busy timeout applies (a deferred upgrade could fail with "database is locked")."""
        with self._lock:
            conn = self.connection
            conn.execute("BEGIN IMMEDIATE")
            try:
                yield conn
                conn.execute("COMMIT")
            except BaseException:
                conn.execute("ROLLBACK")
                raise

    @contextmanager
    def _read(self) -> Iterator[sqlite3.Connection]:
        """One read transaction: every query inside sees the same snapshot."""
        with self._lock:
            conn = self.connection
            conn.execute("BEGIN")
            try:
                yield conn
            finally:
                conn.execute("COMMIT")

    # ------------------------------------------------------------------ scenes and candidates

    def register_scene(self, name: str, content_hash: str, source: str | os.PathLike[str] | None = None) -> bool:
        """Register a scene, or update its content hash; return True if the hash changed.

        Use the name and hash of ``core.scene_io.scene_identity`` (see
        :meth:`register_identity`). ``source``, the folder or ``.npz`` the scene was read
        from, is remembered (when given) so that training can find it again.

        A changed hash is logged: labels point at candidate keys, which are a function
        of the scene's content, so a changed scene may leave labels on stale keys.
        """
        _check_name("scene", name)
        _check_name("content_hash", content_hash)
        source_text = None if source is None else str(Path(source).resolve())
        with self._write() as conn:
            row = conn.execute("SELECT content_hash FROM scenes WHERE name = ?", (name,)).fetchone()
            if row is None:
                conn.execute(
                    "INSERT INTO scenes (name, content_hash, registered_at, source) VALUES (?, ?, ?, ?)",
                    (name, content_hash, time.time(), source_text),
                )
                return False
            if source_text is not None:
                conn.execute("UPDATE scenes SET source = ? WHERE name = ?", (source_text, name))
            if row[0] == content_hash:
                return False
            conn.execute("UPDATE scenes SET content_hash = ? WHERE name = ?", (content_hash, name))
        logger.warning("%s: scene %r changed content (hash %s -> %s)", self.path, name, row[0], content_hash)
        return True

    def register_identity(self, identity: SceneIdentity) -> bool:
        """Register a scene by its ``core.scene_io.SceneIdentity`` (name, content hash, source path)."""
        return self.register_scene(identity.name, identity.content_hash, identity.path)

    def scenes(self) -> list[SceneRecord]:
        """Every registered scene, by name."""
        with self._read() as conn:
            rows = conn.execute(
                "SELECT s.name, s.content_hash, (SELECT COUNT(*) FROM candidates c WHERE c.scene = s.name), "
                "s.source FROM scenes s ORDER BY s.name"
            ).fetchall()
        return [SceneRecord(name, content_hash, count, source) for name, content_hash, count, source in rows]

    def has_scene(self, name: str) -> bool:
        """Whether a scene of that name is registered (one index lookup; nothing counted)."""
        with self._read() as conn:
            return conn.execute("SELECT 1 FROM scenes WHERE name = ?", (name,)).fetchone() is not None

    def scene(self, name: str) -> SceneRecord | None:
        """The registered scene of that name, or None."""
        with self._read() as conn:
            row = conn.execute(
                "SELECT s.name, s.content_hash, (SELECT COUNT(*) FROM candidates c WHERE c.scene = s.name), "
                "s.source FROM scenes s WHERE s.name = ?",
                (name,),
            ).fetchone()
        return None if row is None else SceneRecord(*row)

    def add_candidates(self, scene: str, planner: str, grasps: object) -> int:
        """Store (or update) the geometry of candidates; return how many were written.

        ``grasps`` is any GraspSet-like object with ``keys (N,) str``, ``T_world_grasp
        (N, 4, 4)``, ``width (N,)`` metres, ``contacts_world (N, k, 3)`` metres and
        ``prefilter (N,) int`` codes. Keys already stored get the new geometry; their
        labels are kept.
        """
        _check_name("planner", planner)
        keys = _as_array(grasps, "keys", (), None)
        n = len(keys)
        T_world_grasp = _as_array(grasps, "T_world_grasp", (4, 4), n).astype(np.float64)
        width = _as_array(grasps, "width", (), n).astype(np.float64)
        contacts_world = _as_array(grasps, "contacts_world", (-1, 3), n).astype(np.float64)
        prefilter = _as_array(grasps, "prefilter", (), n).astype(np.int64)
        key_list = [str(k) for k in keys]
        if len(set(key_list)) != n:
            raise LabelValueError("grasps.keys: expected unique keys, got duplicates")
        if any(not k for k in key_list):
            raise LabelValueError("grasps.keys: expected non-empty keys")
        for name, array in (("T_world_grasp", T_world_grasp), ("width", width), ("contacts_world", contacts_world)):
            if not np.all(np.isfinite(array)):
                raise LabelValueError(f"grasps.{name}: expected finite values")
        rows = [
            (scene, key, planner, json.dumps(T.tolist()), float(w), json.dumps(c.tolist()), int(p))
            for key, T, w, c, p in zip(key_list, T_world_grasp, width, contacts_world, prefilter)
        ]
        with self._write() as conn:
            self._require_scene(conn, scene)
            conn.executemany(
                "INSERT INTO candidates (scene, key, planner, T_world_grasp, width, contacts_world, prefilter) "
                "VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT (scene, key) DO UPDATE SET "
                "planner = excluded.planner, T_world_grasp = excluded.T_world_grasp, "
                "width = excluded.width, contacts_world = excluded.contacts_world, "
                "prefilter = excluded.prefilter",
                rows,
            )
        return n

    def candidates(self, scene: str, planner: str | None = None) -> StoredCandidates:
        """The stored geometry of a scene's candidates (of one planner if given), by key.

        Raises LabelValueError when the selected candidates have different contact
        counts k (mixed planners): pass ``planner`` then.
        """
        query = "SELECT key, planner, T_world_grasp, width, contacts_world, prefilter FROM candidates WHERE scene = ?"
        params: tuple[str, ...] = (scene,)
        if planner is not None:
            query += " AND planner = ?"
            params = (scene, planner)
        with self._read() as conn:
            self._require_scene(conn, scene)
            rows = conn.execute(query + " ORDER BY key", params).fetchall()
        contacts = [json.loads(r[4]) for r in rows]
        counts = {len(c) for c in contacts}
        if len(counts) > 1:
            raise LabelValueError(f"scene {scene!r}: candidates have contact counts {sorted(counts)}; pass planner")
        k = counts.pop() if counts else 0
        return StoredCandidates(
            scene=scene,
            keys=np.array([r[0] for r in rows], dtype=str),
            planner=np.array([r[1] for r in rows], dtype=str),
            T_world_grasp=np.array([json.loads(r[2]) for r in rows], dtype=np.float64).reshape(-1, 4, 4),
            width=np.array([r[3] for r in rows], dtype=np.float64),
            contacts_world=np.array(contacts, dtype=np.float64).reshape(len(rows), k, 3),
            prefilter=np.array([r[5] for r in rows], dtype=np.int64),
        )

    def missing_candidates(self, scene: str, keys: Iterable[str]) -> list[str]:
        """The keys among ``keys`` that are not stored candidates of ``scene``, in order."""
        wanted = [str(k) for k in keys]
        with self._read() as conn:
            present = {
                row[0]
                for start in range(0, len(wanted), _SQL_CHUNK)
                for row in conn.execute(
                    "SELECT key FROM candidates WHERE scene = ? AND key IN "
                    f"({','.join('?' * len(wanted[start : start + _SQL_CHUNK]))})",
                    (scene, *wanted[start : start + _SQL_CHUNK]),
                )
            }
        return [k for k in wanted if k not in present]

    def _require_scene(self, conn: sqlite3.Connection, scene: str) -> None:
        if conn.execute("SELECT 1 FROM scenes WHERE name = ?", (scene,)).fetchone() is None:
            raise LabelValueError(
                f"{self.path}: scene: unknown scene {scene!r}; open it in `grasplab serve` "
                "(or call register_scene) first"
            )

    def _require_candidate(self, conn: sqlite3.Connection, scene: str, key: str) -> None:
        found = conn.execute("SELECT 1 FROM candidates WHERE scene = ? AND key = ?", (scene, key))
        if found.fetchone() is None:
            self._require_scene(conn, scene)
            raise LabelValueError(f"{self.path}: key: scene {scene!r} has no candidate {key!r}")

    # ------------------------------------------------------------------ writing labels

    def _append(
        self,
        conn: sqlite3.Connection,
        labeler: str,
        session: str | None,
        scene: str,
        key: str,
        action: str,
        value: int | None,
        source: str,
        reverses: int | None,
        at: float | None = None,
    ) -> int:
        cursor = conn.execute(
            "INSERT INTO events (time, labeler, session, scene, key, action, value, source, reverses) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                time.time() if at is None else at,
                labeler,
                self.session if session is None else session,
                scene,
                key,
                action,
                value,
                source,
                reverses,
            ),
        )
        return int(cursor.lastrowid or 0)

    def label(
        self,
        scene: str,
        key: str,
        value: int,
        labeler: str,
        source: str = "human",
        session: str | None = None,
    ) -> int:
        """Label one candidate 0 (bad), 1 (mediocre) or 2 (perfect); return the event id.

        One transaction: when this returns, the label is on disk.
        """
        value = check_value(value, str(self.path))
        check_source(source, str(self.path))
        _check_name("labeler", labeler)
        with self._write() as conn:
            self._require_candidate(conn, scene, key)
            return self._append(conn, labeler, session, scene, key, "label", value, source, None)

    def label_many(
        self,
        scene: str,
        labels: Mapping[str, int],
        labeler: str,
        source: str = "human",
        session: str | None = None,
    ) -> list[int]:
        """Write several labels (key -> value) in one transaction; return their event ids.

        Either all are written or, on a bad key or value, none.
        """
        check_source(source, str(self.path))
        _check_name("labeler", labeler)
        checked = [(key, check_value(value, str(self.path))) for key, value in labels.items()]
        with self._write() as conn:
            ids = []
            for key, value in checked:
                self._require_candidate(conn, scene, key)
                ids.append(self._append(conn, labeler, session, scene, key, "label", value, source, None))
            return ids

    def clear(
        self,
        scene: str,
        key: str,
        labeler: str,
        source: str = "human",
        session: str | None = None,
    ) -> int:
        """Clear a candidate's label of ``source`` (a lower-priority source then shows); return the event id."""
        check_source(source, str(self.path))
        _check_name("labeler", labeler)
        with self._write() as conn:
            self._require_candidate(conn, scene, key)
            return self._append(conn, labeler, session, scene, key, "clear", None, source, None)

    def undo(self, labeler: str, scene: str, session: str | None = None) -> LabelEvent | None:
        """Reverse ``labeler``'s latest active label or clear in ``scene``.

        Returns the new ``undo`` event (its ``key`` is the candidate affected and
        ``reverses`` the action undone), or None when there is nothing to undo.
        """
        _check_name("labeler", labeler)
        with self._write() as conn:
            target = conn.execute(_UNDO_TARGET_SQL, (scene, labeler)).fetchone()
            if target is None:
                return None
            event_id = self._append(conn, labeler, session, scene, target[1], "undo", None, target[2], target[0])
            return self._event(conn, event_id)

    def redo(self, labeler: str, scene: str, session: str | None = None) -> LabelEvent | None:
        """Reverse ``labeler``'s latest undo in ``scene`` made since their last label or clear.

        Returns the new ``redo`` event, or None when there is nothing to redo.
        """
        _check_name("labeler", labeler)
        with self._write() as conn:
            last_action = conn.execute(_LAST_ACTION_SQL, (scene, labeler)).fetchone()[0]
            target = conn.execute(_REDO_TARGET_SQL, (scene, labeler, last_action or 0)).fetchone()
            if target is None:
                return None
            event_id = self._append(conn, labeler, session, scene, target[1], "redo", None, target[2], target[0])
            return self._event(conn, event_id)

    def auto_label_prefiltered(
        self,
        scene: str,
        keys: Sequence[str] | npt.NDArray[np.str_],
        prefilter_codes: Sequence[int] | npt.NDArray[np.integer],
        labeler: str = AUTO_LABELER,
        codes: Iterable[int] | None = None,
        session: str | None = None,
    ) -> int:
        """Write ``auto`` 0 labels for prefilter rejects, in one transaction (seed 001 §3.6.1).

        keys : (N,) candidate keys
        prefilter_codes : (N,) prefilter codes; those in ``codes`` (default: too narrow,
          too low, colliding) are labeled 0. Keys whose ``auto`` channel already reads 0
          are skipped, so calling twice writes nothing new. Returns the number written.
        """
        bad = set(_prefilter_bad_codes() if codes is None else (int(c) for c in codes))
        key_list = [str(k) for k in np.asarray(keys).reshape(-1)]
        code_list = [int(c) for c in np.asarray(prefilter_codes).reshape(-1)]
        if len(key_list) != len(code_list):
            raise LabelValueError(
                f"prefilter_codes: expected one code per key ({len(key_list)}), got {len(code_list)}"
            )
        _check_name("labeler", labeler)
        targets = [key for key, code in zip(key_list, code_list) if code in bad]
        with self._write() as conn:
            current = {
                row[0]: row[2] for row in conn.execute(_CHANNELS_SQL, (scene,)) if row[1] == "auto"
            }
            written = 0
            for key in dict.fromkeys(targets):
                if current.get(key) == AUTO_BAD_VALUE:
                    continue
                self._require_candidate(conn, scene, key)
                self._append(conn, labeler, session, scene, key, "label", AUTO_BAD_VALUE, "auto", None)
                written += 1
            return written

    # ------------------------------------------------------------------ reading labels

    def current_label_records(self, scene: str) -> dict[str, LabelRecord]:
        """Each labeled candidate's effective label, with its source and labeler, by key."""
        with self._read() as conn:
            rows = conn.execute(_CHANNELS_SQL, (scene,)).fetchall()
        return _effective(rows)

    def current_labels(self, scene: str) -> dict[str, int]:
        """Each labeled candidate's effective label value (human > sim > auto), by key."""
        with self._read() as conn:
            rows = conn.execute(_CHANNELS_SQL, (scene,)).fetchall()
        return {key: winner[0] for key, winner in _winners(rows).items()}

    def current_label(self, scene: str, key: str) -> LabelRecord | None:
        """One candidate's effective label, or None when it has none."""
        with self._read() as conn:
            rows = conn.execute(_CHANNELS_OF_KEY_SQL, (scene, key)).fetchall()
        return _effective(rows).get(key)

    def label_sources(self, scene: str, key: str) -> dict[str, LabelRecord]:
        """A candidate's current label per source (for the inspector: who says what)."""
        with self._read() as conn:
            rows = conn.execute(_CHANNELS_OF_KEY_SQL, (scene, key)).fetchall()
        return {
            source: LabelRecord(value, source, labeler)
            for _, source, value, labeler, _ in rows
            if value is not None
        }

    def history(self, scene: str, key: str) -> list[LabelEvent]:
        """Every event of one candidate (labels, clears, undos and redos), oldest first."""
        with self._read() as conn:
            rows = conn.execute(
                f"SELECT {_EVENT_COLUMNS} FROM events WHERE scene = ? AND key = ? ORDER BY id",
                (scene, key),
            ).fetchall()
        return [LabelEvent(*row) for row in rows]

    def events(self, scenes: Iterable[str] | None = None) -> list[LabelEvent]:
        """The whole log (of the given scenes), oldest first.

        With ``scenes`` the filter is in SQL (the ``(scene, ...)`` indexes): only those
        scenes' events are read, however long the other scenes' logs are.
        """
        with self._read() as conn:
            if scenes is None:
                rows = conn.execute(f"SELECT {_EVENT_COLUMNS} FROM events ORDER BY id").fetchall()
            else:
                names = sorted({str(name) for name in scenes})
                rows = [
                    row
                    for start in range(0, len(names), _SQL_CHUNK)
                    for row in conn.execute(
                        f"SELECT {_EVENT_COLUMNS} FROM events WHERE scene IN "
                        f"({','.join('?' * len(names[start : start + _SQL_CHUNK]))}) ORDER BY id",
                        names[start : start + _SQL_CHUNK],
                    )
                ]
                if len(names) > _SQL_CHUNK:
                    rows.sort(key=lambda row: row[0])
        return [LabelEvent(*row) for row in rows]

    def count_events(self, scene: str | None = None) -> int:
        """Number of events in the log (of one scene: counted on its index)."""
        with self._read() as conn:
            if scene is None:
                return int(conn.execute("SELECT COUNT(*) FROM events").fetchone()[0])
            return int(conn.execute("SELECT COUNT(*) FROM events WHERE scene = ?", (scene,)).fetchone()[0])

    def _event(self, conn: sqlite3.Connection, event_id: int) -> LabelEvent:
        row = conn.execute(f"SELECT {_EVENT_COLUMNS} FROM events WHERE id = ?", (event_id,)).fetchone()
        return LabelEvent(*row)

    def progress(self, scene: str) -> Progress:
        """Labeled / total candidates of a scene, by class and by winning source."""
        with self._read() as conn:
            self._require_scene(conn, scene)
            total = int(conn.execute("SELECT COUNT(*) FROM candidates WHERE scene = ?", (scene,)).fetchone()[0])
            winners = _winners(conn.execute(_CHANNELS_SQL, (scene,)).fetchall())
        by_class = dict.fromkeys(LABEL_VALUES, 0)
        by_source = dict.fromkeys(SOURCES, 0)
        for value, source, _ in winners.values():
            by_class[value] += 1
            by_source[source] += 1
        return Progress(scene, total, len(winners), by_class, by_source)

    # ------------------------------------------------------------------ resume

    def save_resume(
        self, labeler: str, scene: str, selected_key: str | None, filter_state: Mapping[str, Any]
    ) -> None:
        """Remember where ``labeler`` is in ``scene``: the selected key and the filter state.

        ``filter_state`` must be JSON-serialisable.
        """
        _check_name("labeler", labeler)
        try:
            state = json.dumps(dict(filter_state), sort_keys=True)
        except (TypeError, ValueError) as exc:
            raise LabelValueError(f"filter_state: expected a JSON-serialisable dict ({exc})") from None
        with self._write() as conn:
            self._require_scene(conn, scene)
            conn.execute(
                "INSERT OR REPLACE INTO resume (labeler, scene, selected_key, filter_state, saved_at) "
                "VALUES (?, ?, ?, ?, ?)",
                (labeler, scene, selected_key, state, time.time()),
            )

    def load_resume(self, labeler: str, scene: str | None = None) -> ResumeState | None:
        """Where ``labeler`` left off in ``scene`` (or in the scene they saved last), or None."""
        query = "SELECT labeler, scene, selected_key, filter_state, saved_at FROM resume WHERE labeler = ?"
        params: tuple[str, ...] = (labeler,)
        if scene is not None:
            query += " AND scene = ?"
            params = (labeler, scene)
        with self._read() as conn:
            row = conn.execute(query + " ORDER BY id DESC LIMIT 1", params).fetchone()
        if row is None:
            return None
        return ResumeState(row[0], row[1], row[2], json.loads(row[3]), row[4])


def _winners(rows: Iterable[tuple[str, str, int | None, str, int]]) -> dict[str, tuple[int, str, str]]:
    """Fold per-(key, source) channel rows into each key's highest-priority (value, source, labeler)."""
    best: dict[str, tuple[int, str, str]] = {}
    rank = SOURCE_RANK
    for key, source, value, labeler, _ in rows:
        if value is None:
            continue
        current = best.get(key)
        if current is None or rank[source] < rank[current[1]]:
            best[key] = (value, source, labeler)
    return best


def _effective(rows: Iterable[tuple[str, str, int | None, str, int]]) -> dict[str, LabelRecord]:
    """Like :func:`_winners`, as LabelRecords."""
    return {key: LabelRecord._make(winner) for key, winner in _winners(rows).items()}
