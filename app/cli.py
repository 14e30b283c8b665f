"""The `grasplab` command line: a lazy dispatcher over tyro-typed subcommands.

Each subcommand is a typed function in ``app/commands/<module>.py``. Modules are
imported only when their command runs, so `grasplab info` never pays for viser or
pybullet. Nested groups (``grasplab labels stats``) are dicts of the same shape.
"""

from __future__ import annotations

import importlib
import logging
import sys
from collections.abc import Callable, Sequence

from core.errors import GraspLabError

# name -> "module:function" (relative to app.commands), or a nested group.
CommandTable = dict[str, "str | CommandTable"]

COMMANDS: CommandTable = {
    "info": "scene_cmds:info",
    "import-cloud": "scene_cmds:import_cloud",
    "export-cloud": "scene_cmds:export_cloud",
    "serve": "serve:serve",
    "plan": "plan:plan",
    "features": "plan:features",
    "generate": "generate:generate",
    "labels": {"stats": "labels:stats", "export": "labels:export", "import": "labels:import_", "undo": "labels:undo", "redo": "labels:redo"},
    "label": "labels:label",
    "sim": "sim:sim",
    "simlabel": "sim:simlabel",
    "eval": "sim:eval_",
    "train": "train:train",
    "cnn": {"generate": "cnn:generate", "stats": "cnn:stats", "train": "cnn:train", "evaluate": "cnn:evaluate", "export": "cnn:export", "sim": "cnn:sim", "label": "cnn:label"},
}

EXIT_USAGE = 2  # user mistakes: bad scene, bad argument


def _describe(table: CommandTable, prefix: str) -> str:
    lines = [f"usage: {prefix} COMMAND [ARGS]", "", "commands:"]
    lines += [f"  {name}" for name in sorted(table)]
    lines.append(f"\nRun `{prefix} COMMAND --help` for a command's options.")
    return "\n".join(lines)


def _resolve(spec: str) -> Callable[..., object]:
    module_name, function_name = spec.split(":")
    module = importlib.import_module(f"app.commands.{module_name}")
    return getattr(module, function_name)


def run(argv: Sequence[str], table: CommandTable = COMMANDS, prog: str = "grasplab") -> int:
    """Dispatch ``argv`` (without the program name) to its subcommand; return an exit code."""
    import tyro

    if not argv or argv[0] in ("-h", "--help"):
        print(_describe(table, prog))
        return 0 if argv else EXIT_USAGE
    name, rest = argv[0], list(argv[1:])
    if name not in table:
        print(f"{prog}: error: unknown command {name!r}; choose from {sorted(table)}", file=sys.stderr)
        return EXIT_USAGE
    entry = table[name]
    if isinstance(entry, dict):
        return run(rest, entry, f"{prog} {name}")
    function = _resolve(entry)
    result = tyro.cli(function, args=rest, prog=f"{prog} {name}")
    return int(result) if isinstance(result, int) else 0


def entrypoint() -> None:
    """Console-script entry: user mistakes print one line to stderr and exit 2."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        code = run(sys.argv[1:])
    except GraspLabError as exc:
        print(f"grasplab: error: {exc}", file=sys.stderr)
        code = EXIT_USAGE
    except (ValueError, FileNotFoundError, PermissionError) as exc:
        print(f"grasplab: error: {exc}", file=sys.stderr)
        code = EXIT_USAGE
    except KeyboardInterrupt:
        code = 130
    sys.exit(code)
