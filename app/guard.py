"""Guarded callbacks: a failing callback notifies its client and logs; the server stays up."""

from __future__ import annotations

import contextlib
import functools
import logging
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import viser

from core.errors import GraspLabError

logger = logging.getLogger("grasplab.app")
F = TypeVar("F", bound=Callable[..., Any])
USER_ERRORS = (GraspLabError, ValueError, FileNotFoundError, PermissionError)


def notify_error(client: viser.ClientHandle | None, title: str, exc: BaseException) -> None:
    """Show one error line to one client (no traceback in the browser)."""
    if client is None:
        return
    try:
        client.add_notification(
            title=title, body=str(exc) or type(exc).__name__, color="red", auto_close_seconds=12.0
        )
    except Exception:  # the client may have gone away mid-update
        logger.debug("could not notify client %s", getattr(client, "client_id", "?"))


def guarded(client: viser.ClientHandle | None, title: str) -> Callable[[F], F]:
    """Wrap a GUI callback so that an exception becomes a notification to ``client``.

    User mistakes (GraspLabError, ValueError, ...) are logged as one line; anything else
    is logged with its traceback. The exception never reaches viser's thread pool.
    """

    def decorate(callback: F) -> F:
        @functools.wraps(callback)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return callback(*args, **kwargs)
            except USER_ERRORS as exc:
                logger.warning("%s: %s", title, exc)
                notify_error(client, title, exc)
            except Exception as exc:
                logger.exception("%s failed", title)
                notify_error(client, title, exc)
            return None

        return wrapper  # type: ignore[return-value]

    return decorate


@contextlib.contextmanager
def exclusive_job(
    client: viser.ClientHandle,
    lock: threading.Lock,
    what: str,
    button: viser.GuiButtonHandle | None = None,
    progress: viser.GuiProgressBarHandle | None = None,
    start: float = 0.0,
) -> Iterator[bool]:
    """Run one long job at a time under ``lock``, with its button disabled and progress shown.

    Yields False (after telling the client) when a job already holds the lock: a second
    press while one runs is refused, not queued.
    """
    if not lock.acquire(blocking=False):
        client.add_notification(
            f"{what} busy", f"A {what.lower()} run is already in progress.", color="yellow", auto_close_seconds=5.0
        )
        yield False
        return
    try:
        if button is not None:
            button.disabled = True
        if progress is not None:
            progress.visible = True
            progress.value = start
        yield True
    finally:
        if progress is not None:
            progress.visible = False
        if button is not None:
            button.disabled = False
        lock.release()
