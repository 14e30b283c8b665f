"""The default-ranker manifest: the never-worse rule, a round trip, malformed files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from core.ranking.default import ManifestError, decide, default_ranker, write_manifest


def test_model_only_when_at_least_the_heuristic_on_every_kind():
    assert decide({"single": {"heuristic": 0.9, "model": 0.9}, "pile": {"heuristic": 0.8, "model": 0.85}})[0] == "model"
    choice, reason = decide({"single": {"heuristic": 0.9, "model": 0.95}, "pile": {"heuristic": 0.8, "model": 0.79}})
    assert choice == "heuristic"
    assert "pile 79.0 % < 80.0 %" in reason and "single" not in reason
    assert decide({})[0] == "heuristic"


def test_round_trip_and_missing_manifest(tmp_path: Path):
    (tmp_path / "m.json").write_text("{}")
    manifest = tmp_path / "default.json"
    assert default_ranker(manifest).model_path is None  # no manifest yet: the heuristic
    shipped = write_manifest({"pile": {"heuristic": 0.7, "model": 0.8}}, "m.json", manifest, {"rounds": 100})
    assert shipped.ranker == "model" and shipped.model_path == tmp_path / "m.json"
    assert json.loads(manifest.read_text())["rounds"] == 100
    assert default_ranker(manifest).eval == {"pile": {"heuristic": 0.7, "model": 0.8}}
    (tmp_path / "m.json").write_text('{"changed": true}')  # retrained, not re-evaluated
    stale = default_ranker(manifest)
    assert stale.ranker == "heuristic" and "changed since it was evaluated" in stale.reason
    worse = write_manifest({"pile": {"heuristic": 0.7, "model": 0.6}}, "m.json", manifest)
    assert worse.ranker == "heuristic" and worse.model_path is None


@pytest.mark.parametrize(
    ("document", "field"),
    [
        ("not json", "(file)"),
        ("[]", "(file)"),
        ('{"model": "m.json"}', "ranker"),
        ('{"ranker": "best", "model": "m.json"}', "ranker"),
        ('{"ranker": "model", "model": "../escape.json"}', "model"),
        ('{"ranker": "model", "model": "absent.json"}', "model"),
        ('{"ranker": "heuristic", "model": "m.json", "eval": []}', "eval"),
    ],
)
def test_malformed_manifests_name_the_field(tmp_path: Path, document: str, field: str):
    path = tmp_path / "default.json"
    path.write_text(document)
    with pytest.raises(ManifestError) as info:
        default_ranker(path)
    assert info.value.field == field and str(path) in str(info.value)
