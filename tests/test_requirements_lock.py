"""requirements.lock (issue 12 §4): exact versions of every dependency, used by `make setup`,
consistent with pyproject.toml's ranges and with the environment the tests run in."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def _lock_module():
    spec = importlib.util.spec_from_file_location("lock_requirements", ROOT / "scripts" / "lock_requirements.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def test_every_line_is_an_exact_pin() -> None:
    lines = [ln for ln in (ROOT / "requirements.lock").read_text().splitlines() if ln and not ln.startswith("#")]
    assert len(lines) > 50
    for line in lines:
        assert re.fullmatch(r"[a-z0-9][a-z0-9.\-]*==[0-9][0-9A-Za-z.!]*", line), line
    names = [line.split("==")[0] for line in lines]
    assert names == sorted(names) and len(set(names)) == len(names)


def test_the_pins_satisfy_pyproject_and_close_over_the_dependencies() -> None:
    lock = _lock_module()
    pins = lock.read_lock()
    for requirement in lock.direct_requirements():
        name = canonicalize_name(requirement.name)
        assert name in pins, f"{requirement} is not pinned"
        assert requirement.specifier.contains(Version(pins[name]), prereleases=True), (requirement, pins[name])
    # the lock is exactly what the script derives from pyproject and the installed environment,
    # so the tests run on the locked versions and nothing a dependency needs is missing
    assert lock.lock_text(lock.closure(lock.direct_requirements())) == (ROOT / "requirements.lock").read_text()
    assert lock.main(["--check"]) == 0


def test_make_setup_installs_the_lock_then_the_project_without_dependencies() -> None:
    makefile = (ROOT / "Makefile").read_text()
    recipe = makefile[makefile.index("$(STAMP): pyproject.toml requirements.lock") :].split("\n\n")[0]
    lock_line = recipe.index("pip install --quiet -r requirements.lock")
    project_line = recipe.index("pip install --quiet --no-deps -e '.[dev]'")
    assert lock_line < project_line
