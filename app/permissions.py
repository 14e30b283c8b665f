"""Who may do what: permissions, a client's access, and the labeling tokens (no viser).

A read-only client may open catalogue scenes and change its own view; everything that
writes to the store or costs the server (planning off its defaults, training, simulation,
presenting) needs the token. Labeling also needs a labeler name. With ``--labelers FILE``
each name has its own token, so nobody can write (or undo) under another person's name;
without it names are self-asserted.
"""

from __future__ import annotations

import enum
import hmac
import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from core.errors import FieldError

WRONG_TOKEN_DELAY_S = 1.0  # s before the next token check after a wrong one (server-wide)
MAX_LABELER_CHARS = 64


class Permission(enum.Enum):
    """What an intent needs."""

    VIEW = "view"  # anyone: open catalogue scenes, change one's own view
    PLAN = "plan"  # the token: planner runs off the server's defaults
    SIM = "sim"  # the token: a simulation run
    PRESENT = "present"  # the token and a labeler name: take over the followers' view
    LABEL = "label"  # the token and a labeler name: label, clear, undo, redo, pre-label
    TRAIN = "train"  # the token and a labeler name


NEEDS_LABELER = frozenset({Permission.LABEL, Permission.TRAIN, Permission.PRESENT})  # only labelers present


class Refused(Exception):
    """An intent the client may not perform; ``title`` and the message go to its notification."""

    def __init__(self, title: str, message: str) -> None:
        super().__init__(message)
        self.title = title


@dataclass(frozen=True)
class Access:
    """What one client has shown: whether it is unlocked, and under which name."""

    unlocked: bool
    labeler: str | None


def refusal(permission: Permission, access: Access, action: str) -> Refused | None:
    """Why ``access`` may not perform ``action`` (needing ``permission``), or None if it may."""
    if permission is Permission.VIEW:
        return None
    if not access.unlocked:
        return Refused("Read-only", f"{action} refused: enter the labeling token first.")
    if permission in NEEDS_LABELER and access.labeler is None:
        return Refused("Who is labeling?", f"{action} refused: enter your name in the Labeler box first.")
    return None


def check_labeler_name(name: object) -> str:
    """A labeler name as typed: one line, 1..64 characters; ValueError naming the box otherwise."""
    if not isinstance(name, str):
        raise ValueError("Your name: expected text")
    name = name.strip()
    if not name:
        raise ValueError("Your name: enter a name to label, or choose View only")
    if len(name) > MAX_LABELER_CHARS or any(ch in name for ch in "\n\r\t\0"):
        raise ValueError(f"Labeler: expected a name of at most {MAX_LABELER_CHARS} characters on one line")
    return name


def load_labelers(path: Path) -> dict[str, str]:
    """Read ``--labelers FILE``: a JSON object of labeler name -> token (both non-empty text)."""
    source = str(path)
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FieldError(source, "file", "no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FieldError(source, "file", f"expected a JSON object of name -> token ({exc})") from None
    if not isinstance(data, dict) or not data:
        raise FieldError(source, "labelers", "expected a non-empty JSON object of name -> token")
    labelers: dict[str, str] = {}
    for name, token in data.items():
        try:
            clean = check_labeler_name(name)
        except ValueError as exc:
            raise FieldError(source, f"labelers[{name!r}]", str(exc)) from None
        if not isinstance(token, str) or not token.strip():
            raise FieldError(source, f"labelers[{name!r}]", "expected a non-empty token string")
        labelers[clean] = token.strip()
    return labelers


class TokenGate:
    """Checks submitted tokens: the server's one token, or each labeler's own.

    Checks are serialised server-wide, and a wrong token holds the gate for
    ``delay_s``, so guessing is slow whatever the number of connections.
    """

    def __init__(
        self, token: str | None, labelers: dict[str, str] | None, delay_s: float = WRONG_TOKEN_DELAY_S
    ) -> None:
        self._token = token or None
        self._labelers = dict(labelers or {})
        self._delay_s = delay_s
        self._lock = threading.Lock()

    @property
    def required(self) -> bool:
        """True when clients start read-only (a token or a labelers file is configured)."""
        return self._token is not None or bool(self._labelers)

    @property
    def per_labeler(self) -> bool:
        return bool(self._labelers)

    def check(self, token: object, labeler: str | None) -> bool:
        """True when ``token`` unlocks ``labeler`` (with per-labeler tokens) or the server."""
        if not isinstance(token, str):
            token = ""
        token = token.strip()
        if self._labelers:
            expected = self._labelers.get(labeler or "")
        else:
            expected = self._token
        with self._lock:
            ok = expected is not None and bool(token) and hmac.compare_digest(token.encode(), expected.encode())
            if not ok:
                time.sleep(self._delay_s)
        return ok
