"""Which ranker ships as the default: the trained model only if it beat the heuristic.

``models/default.json`` (the *manifest*) records the decision that ``make model`` and
``make eval`` reached:

.. code-block:: json

    {"ranker": "model" | "heuristic",
     "model": "default_ranker.json",
     "model_sha256": "…",
     "reason": "one line: why",
     "eval": {"<kind>": {"heuristic": 0.91, "model": 0.94}}}

``plan``, ``serve`` and ``eval`` ask :func:`default_ranker` and get either the model's
path or ``None`` (the planner's heuristic score). The rule (issue 11 §3): the model is
the default only if its recorded success rate is at least the heuristic's in every scene
kind of the held-out evaluation; otherwise the heuristic is, and the reason says why.
Without a manifest, or when the model file is not the one that was evaluated (its
SHA-256 differs: ``make model`` ran again but ``make eval`` did not), the heuristic is
the default and the reason says so.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.errors import FieldError

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
DEFAULT_MANIFEST = MODELS_DIR / "default.json"
DEFAULT_MODEL_FILE = MODELS_DIR / "default_ranker.json"
CHOICES = ("model", "heuristic")


class ManifestError(FieldError):
    """The default-ranker manifest is malformed (names the file and the field)."""


@dataclass(frozen=True)
class DefaultRanker:
    """The shipped default.

    Attributes:
        ranker: ``model`` or ``heuristic``.
        model_path: the model JSON when ``ranker == "model"``, else None.
        reason: one line, why this one.
        eval: kind -> {"heuristic": success rate, "model": success rate} as recorded.
    """

    ranker: str
    model_path: Path | None
    reason: str
    eval: Mapping[str, Mapping[str, float]]

    @property
    def label(self) -> str:
        """A short name for logs: the model file or ``heuristic``."""
        return str(self.model_path) if self.model_path is not None else "heuristic"


def decide(success: Mapping[str, Mapping[str, float]]) -> tuple[str, str]:
    """The rule: ``model`` only if its success rate is >= the heuristic's in every kind.

    Args:
        success: kind -> {"heuristic": rate, "model": rate}, rates in [0, 1].

    Returns:
        (choice, reason).
    """
    if not success:
        return "heuristic", "no held-out evaluation of the model is recorded"
    worse = [
        f"{kind} {100 * rates['model']:.1f} % < {100 * rates['heuristic']:.1f} %"
        for kind, rates in sorted(success.items())
        if rates["model"] < rates["heuristic"]
    ]
    if worse:
        return "heuristic", "the model is below the heuristic on the held-out eval: " + ", ".join(worse)
    shown = ", ".join(
        f"{kind} {100 * r['model']:.1f} % vs {100 * r['heuristic']:.1f} %" for kind, r in sorted(success.items())
    )
    return "model", f"the model is at least the heuristic on every kind of the held-out eval: {shown}"


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_manifest(
    success: Mapping[str, Mapping[str, float]],
    model_file: str = DEFAULT_MODEL_FILE.name,
    path: Path = DEFAULT_MANIFEST,
    extra: Mapping[str, Any] | None = None,
) -> DefaultRanker:
    """Apply :func:`decide` to the model file beside ``path`` and write the manifest; returns what it says."""
    choice, reason = decide(success)
    document = {
        "ranker": choice,
        "model": model_file,
        "model_sha256": file_sha256(path.parent / model_file),
        "reason": reason,
        "eval": {kind: dict(rates) for kind, rates in sorted(success.items())},
        **(dict(extra) if extra else {}),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=2, sort_keys=True) + "\n")
    return default_ranker(path)


def _field(document: Mapping[str, Any], name: str, path: Path) -> Any:
    if name not in document:
        raise ManifestError(str(path), name, "missing")
    return document[name]


def default_ranker(path: Path = DEFAULT_MANIFEST) -> DefaultRanker:
    """What the manifest at ``path`` says ships as the default.

    Raises:
        ManifestError: the file is not valid JSON or a field is wrong (names the field).
    """
    if not path.is_file():
        return DefaultRanker("heuristic", None, f"no manifest at {path} (run `make model`)", {})
    try:
        document = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ManifestError(str(path), "(file)", f"not a JSON document: {exc}") from None
    if not isinstance(document, dict):
        raise ManifestError(str(path), "(file)", "expected a JSON object")
    choice = _field(document, "ranker", path)
    if choice not in CHOICES:
        raise ManifestError(str(path), "ranker", f"expected one of {CHOICES}, got {choice!r}")
    model_name = _field(document, "model", path)
    if not isinstance(model_name, str) or Path(model_name).name != model_name:
        raise ManifestError(str(path), "model", "expected a file name beside the manifest")
    recorded = document.get("eval", {})
    if not isinstance(recorded, dict):
        raise ManifestError(str(path), "eval", "expected an object kind -> rates")
    model_path = path.parent / model_name
    if choice == "model" and not model_path.is_file():
        raise ManifestError(str(path), "model", f"{model_path} does not exist")
    if choice == "model" and file_sha256(model_path) != document.get("model_sha256"):
        reason = f"{model_path.name} changed since it was evaluated (run `make eval`); using the heuristic"
        return DefaultRanker("heuristic", None, reason, recorded)
    return DefaultRanker(
        ranker=choice,
        model_path=model_path if choice == "model" else None,
        reason=str(document.get("reason", "")),
        eval=recorded,
    )
