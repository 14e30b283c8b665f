"""Binding widgets to intents, and setting widgets from state without firing their callbacks.

viser calls a widget's update callbacks when code assigns its ``value`` too (with no
client). Every callback bound here ignores such events, so ``show`` (an assignment)
never re-enters the session. Callbacks are ``async``: viser awaits them on its event
loop in the order the client's messages arrive, and each only hands one intent to the
session's queue, so the session applies a client's intents in arrival order.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from app.intents import Intent

logger = logging.getLogger("grasplab.app")
Dispatch = Callable[[Intent], None]


def show(handle: Any, value: object) -> None:
    """Set a widget's value from the state (sends only a change; fires no bound callback)."""
    if handle.value != value:
        handle.value = value


def show_options(handle: Any, options: tuple[str, ...] | list[str], value: str) -> None:
    """Set a dropdown's options and value from the state."""
    options = tuple(options)
    if tuple(handle.options) != options:
        handle.options = options
    show(handle, value)


def _queue(dispatch: Dispatch, make: Callable[[Any], Intent], event: Any, value: object) -> None:
    try:
        dispatch(make(value))
    except Exception:  # never let a bad value reach viser's message loop
        logger.exception("could not queue an intent")


def on_value(handle: Any, dispatch: Dispatch, make: Callable[[object], Intent]) -> None:
    """A client's change of ``handle`` becomes ``make(value)``, queued in arrival order."""

    @handle.on_update
    async def _(event: Any) -> None:
        if event.client is None:
            return  # set by the server (``show``), not by the client
        _queue(dispatch, make, event, handle.value)


def on_press(handle: Any, dispatch: Dispatch, make: Callable[[], Intent]) -> None:
    """A button press (or a command's hotkey) becomes ``make()``, queued in arrival order."""

    async def callback(event: Any) -> None:
        if event.client is None:
            return
        _queue(dispatch, lambda _value: make(), event, None)

    if hasattr(handle, "on_trigger"):
        handle.on_trigger(callback)
    else:
        handle.on_click(callback)


def on_submit(form: Any, dispatch: Dispatch, make: Callable[[], Intent]) -> None:
    """A form's submit (Enter in one of its text boxes) becomes ``make()``, queued in arrival order."""

    @form.on_submit
    async def _(event: Any) -> None:
        if event.client is None:
            return
        _queue(dispatch, lambda _value: make(), event, None)
