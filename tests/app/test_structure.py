"""The structure of app/: an import graph with no cycle, dependencies pointing down, and
one ``require`` in every intent handler."""

from __future__ import annotations

import ast
import inspect
import textwrap
from pathlib import Path

import pytest

import app
from app import intents
from app.session import Session

APP = Path(app.__file__).parent
NO_VIEWER = ("cache", "config", "contributions", "events", "intents", "markup", "permissions", "records", "services", "state",
             "validate", "view_model", "colormap", "inspector_text")
WRITE_OR_COST = {  # the intents that need more than VIEW (issue 12 §2)
    intents.Replan, intents.Label, intents.ClearLabel, intents.Undo, intents.Redo, intents.Prelabel,
    intents.Train, intents.RunSim, intents.SetPresent,
    intents.SetAdjustView,  # the hand camera view runs the adjustment in a sim worker (seed 004): SIM
}


def module_name(path: Path) -> str:
    parts = path.relative_to(APP.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Every module ``path`` imports (at any depth: in functions and TYPE_CHECKING blocks too)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return found


def app_graph() -> dict[str, set[str]]:
    """app module -> the app modules it imports (app.commands, the CLI, is left out)."""
    modules = {module_name(p): p for p in APP.rglob("*.py") if "commands" not in p.parts and p.name != "cli.py"}
    return {name: {m for m in imports_of(path) if m in modules and m != name} for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a path, or None (depth-first search with colours)."""
    colour = dict.fromkeys(graph, 0)
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        colour[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if colour[nxt] == 1:
                return [*stack[stack.index(nxt):], nxt]
            if colour[nxt] == 0 and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        colour[node] = 2
        return None

    for node in sorted(graph):
        if colour[node] == 0 and (cycle := visit(node)):
            return cycle
    return None


def test_cycle_finder_finds_a_cycle() -> None:  # the oracle can fail
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_app_import_graph_has_no_cycle() -> None:
    graph = app_graph()
    assert "app.session" in graph and "app.panels.labeling" in graph
    assert find_cycle(graph) is None, find_cycle(graph)


def test_dependencies_point_down() -> None:
    graph = app_graph()
    panels = {name for name in graph if name.startswith("app.panels.")}
    for panel in panels:
        assert not graph[panel] & (panels | {"app.session", "app.services", "app.server"}), (panel, graph[panel])
    assert "app.server" not in graph["app.session"]
    for name in graph:
        if name != "app.server":
            assert "app.server" not in graph[name], name


@pytest.mark.parametrize("name", NO_VIEWER)
def test_shared_modules_import_no_viser(name: str) -> None:
    imported = imports_of(APP / f"{name}.py")
    assert not {m for m in imported if m == "viser" or m.startswith("viser.")}, name


def require_calls(function) -> list[ast.Call]:
    tree = ast.parse(textwrap.dedent(inspect.getsource(function)))
    return [
        node for node in ast.walk(tree)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "require"
    ]


def test_every_intent_has_a_handler_with_one_require() -> None:
    all_intents = intents.all_intents()
    assert len(all_intents) >= 30
    needing_more_than_view = set()
    for intent in all_intents:
        handler = getattr(Session, intent.handler_name(), None)
        assert handler is not None, f"no Session.{intent.handler_name()} for {intent.__name__}"
        calls = require_calls(handler)
        assert len(calls) == 1, f"{intent.__name__}: expected one require, found {len(calls)}"
        first = textwrap.dedent(inspect.getsource(handler)).split("\n")
        assert "require" in "\n".join(first[1:4]), f"{intent.__name__}: require is not at the top of its handler"
        permissions = {
            node.attr for node in ast.walk(calls[0]) if isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name) and node.value.id == "Permission"
        }
        assert permissions, intent.__name__
        if permissions - {"VIEW"}:
            needing_more_than_view.add(intent)
    assert needing_more_than_view == WRITE_OR_COST
