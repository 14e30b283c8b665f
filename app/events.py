"""Events between sessions, and the hub that carries them (no viser).

A session publishes what others may need to know (labels changed, a model was
trained, the presenter moved); the hub hands each event to every other registered
session through ``Subscriber.notify``. The hub knows sessions only through that
protocol, and sessions never call each other.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Protocol


@dataclass(frozen=True)
class Event:
    """Base of every event; ``origin`` is the client id that caused it."""

    origin: int


@dataclass(frozen=True)
class LabelsChanged(Event):
    scene: str  # the scene's name in the label store (its identity's name)


@dataclass(frozen=True)
class ModelsChanged(Event):
    names: tuple[str, ...]


@dataclass(frozen=True)
class PresenterChanged(Event):
    presenter: int | None  # client id, None when nobody presents


@dataclass(frozen=True)
class ViewShared(Event):
    """The presenter's scene and selection."""

    scene: str | None
    key: str | None


@dataclass(frozen=True)
class ReplayShared(Event):
    """The presenter ran a candidate in sim: followers replay it too."""

    outcome: Any  # sim.execute.GraspOutcome
    key: str | None
    mode: str


class Subscriber(Protocol):
    """What the hub needs of a session."""

    @property
    def client_id(self) -> int: ...

    def notify(self, event: Event) -> None:
        """Queue ``event`` for this session (must not block)."""
        ...


class Hub:
    """Publishes events to sessions; holds who presents and what they last showed."""

    def __init__(self) -> None:
        self._subscribers: dict[int, Subscriber] = {}
        self._lock = threading.Lock()
        self._presenter: int | None = None
        self._presenter_view: ViewShared | None = None

    def subscribe(self, subscriber: Subscriber) -> None:
        with self._lock:
            self._subscribers[subscriber.client_id] = subscriber

    def unsubscribe(self, client_id: int) -> None:
        with self._lock:
            self._subscribers.pop(client_id, None)
            gone_presenter = self._presenter == client_id
        if gone_presenter:
            self.set_presenter(client_id, None)

    def client_ids(self) -> list[int]:
        with self._lock:
            return list(self._subscribers)

    @property
    def presenter(self) -> int | None:
        return self._presenter

    @property
    def presenter_view(self) -> ViewShared | None:
        """The presenter's last shared view (what a new follower opens)."""
        with self._lock:
            return self._presenter_view if self._presenter is not None else None

    def publish(self, event: Event, include_origin: bool = False) -> None:
        """Hand ``event`` to every session (except its origin, unless ``include_origin``)."""
        with self._lock:
            if isinstance(event, ViewShared | ReplayShared) and event.origin != self._presenter:
                return  # only the presenter's view and replays are shared
            if isinstance(event, ViewShared):
                self._presenter_view = event
            targets = [s for cid, s in self._subscribers.items() if include_origin or cid != event.origin]
        for subscriber in targets:
            subscriber.notify(event)

    def set_presenter(self, origin: int, presenter: int | None) -> None:
        """Make ``presenter`` present (None: nobody); everyone, the origin too, hears of it."""
        with self._lock:
            if presenter is None and self._presenter not in (None, origin):
                return  # only the presenter stops presenting
            self._presenter = presenter
            self._presenter_view = None
        self.publish(PresenterChanged(origin, presenter), include_origin=True)
