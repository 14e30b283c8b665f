"""The one planner interface: every planner and every post-planner stage, by name.

A planner turns a scene into a ``GraspSet`` (DESIGN.md: one record between every
layer). Each planner:

- has a registry ``name`` that is also the prefix of its candidates' keys
  (``edge:…`` for edge pairs); a key is a pure function of the scene and the
  candidate's geometry, so labels keep pointing at the same grasp after a re-plan;
- has a gripper ``kind`` (``two_finger`` | ``suction`` | ``three_finger``);
- can recompute exactly the candidates with given keys (``features_for_keys``), so a
  plan always shows every labeled key whatever the sample, and training can rebuild
  the feature rows of stored labels.

A *stage* runs after any planner and returns a new ``GraspSet`` of the same keys
(for example grasp adjustment, seed 004): ``apply(scene, grasps, seed)``.

Planners register a factory under their name; callers (CLI, app, eval, sim-labeling)
only ever use :func:`get_planner` / :func:`get_stage`, so a new planner needs no edit
outside its own module and one ``register_planner`` line in
``core/planners/__init__.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from core.grasps import GraspSet
from core.scene import Scene

Progress = Callable[[float, str], None]
KEY_SEPARATOR = ":"


@runtime_checkable
class Planner(Protocol):
    """What every planner offers.

    Attributes:
        name: registry name; also the key prefix of its candidates.
        kind: gripper kind of its candidates.
    """

    name: str
    kind: str

    def plan(self, scene: Scene, seed: int = 0, progress: Progress | None = None) -> GraspSet:
        """Candidates for ``scene``; ``quality`` = the planner's own metric, ``scores`` = quality."""
        ...

    def features_for_keys(self, scene: Scene, keys: Sequence[str]) -> GraspSet:
        """Exactly the candidates with these keys, in this order (ValueError naming a bad key)."""
        ...


@runtime_checkable
class GraspStage(Protocol):
    """A stage run after any planner (e.g. adjustment); keeps the keys, may change poses."""

    name: str

    def apply(self, scene: Scene, grasps: GraspSet, seed: int = 0) -> GraspSet:
        """The adjusted candidates, same keys and order as ``grasps``."""
        ...


@dataclass(frozen=True)
class RegistryEntry:
    """One registered planner or stage.

    Attributes:
        name: registry name.
        factory: ``factory(**options)`` builds the planner or stage.
        summary: one line for ``--help`` and the browser's planner dropdown.
        kind: the gripper kind (planners), or "" (stages).
        key_prefix: the prefix of the planner's candidate keys (defaults to ``name``).
    """

    name: str
    factory: Callable[..., Any]
    summary: str
    kind: str = ""
    key_prefix: str = ""


_PLANNERS: dict[str, RegistryEntry] = {}
_STAGES: dict[str, RegistryEntry] = {}


def _register(table: dict[str, RegistryEntry], entry: RegistryEntry, what: str) -> None:
    if not entry.name or KEY_SEPARATOR in entry.name:
        raise ValueError(f"{what} name {entry.name!r}: expected a non-empty name without {KEY_SEPARATOR!r}")
    if entry.name in table and table[entry.name].factory is not entry.factory:
        raise ValueError(f"{what} name {entry.name!r}: already registered")
    table[entry.name] = entry


def register_planner(
    name: str, factory: Callable[..., Planner], summary: str, kind: str, key_prefix: str | None = None
) -> None:
    """Register a planner factory under ``name``; its keys start with ``key_prefix`` (default ``name``)."""
    _register(_PLANNERS, RegistryEntry(name, factory, summary, kind, key_prefix or name), "planner")


def register_stage(name: str, factory: Callable[..., GraspStage], summary: str) -> None:
    """Register a post-planner stage factory under ``name``."""
    _register(_STAGES, RegistryEntry(name, factory, summary), "stage")


def _lookup(table: dict[str, RegistryEntry], name: str, what: str) -> RegistryEntry:
    try:
        return table[name]
    except KeyError:
        known = ", ".join(sorted(table)) or "none"
        raise ValueError(f"{what} {name!r}: unknown; expected one of {known}") from None


def get_planner(name: str, **options: Any) -> Planner:
    """A new planner by registry name; ValueError naming the known ones if unknown."""
    return _lookup(_PLANNERS, name, "planner").factory(**options)


def get_stage(name: str, **options: Any) -> GraspStage:
    """A new post-planner stage by registry name."""
    return _lookup(_STAGES, name, "stage").factory(**options)


def planner_entries() -> tuple[RegistryEntry, ...]:
    """Every registered planner, by name."""
    return tuple(_PLANNERS[name] for name in sorted(_PLANNERS))


def stage_entries() -> tuple[RegistryEntry, ...]:
    """Every registered stage, by name."""
    return tuple(_STAGES[name] for name in sorted(_STAGES))


def key_planner(key: str) -> str:
    """The planner name a key belongs to (its prefix); ValueError if it has none."""
    prefix, separator, rest = str(key).partition(KEY_SEPARATOR)
    if not separator or not prefix or not rest:
        raise ValueError(f"key {key!r}: expected '<planner>:<geometry>'")
    return prefix


def planner_for_key(key: str, **options: Any) -> Planner:
    """A new instance of the registered planner whose candidates have this key's prefix."""
    prefix = key_planner(key)
    for entry in _PLANNERS.values():
        if entry.key_prefix == prefix:
            return entry.factory(**options)
    raise ValueError(f"key {key!r}: no registered planner makes '{prefix}:' keys")
