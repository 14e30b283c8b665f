"""The held-out evaluation that decides the default ranker (``make eval``).

Runs VGN's clutter-removal protocol (``sim.evaluate``) on scenes no training or tuning
used (seed 0, scene indices from 0; the default model trains on seed 1000, indices from
10 000) for the heuristic and for ``models/default_ranker.json`` side by side, per scene
kind, and writes ``docs/eval/`` (CSVs, summaries, gallery, chart) and the manifest
``models/default.json``: the model is the default only if its grasp success rate is at
least the heuristic's on every kind (``core.ranking.default``).
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import tyro

from core.ranking.default import DEFAULT_MANIFEST, DEFAULT_MODEL_FILE, write_manifest
from sim.evaluate import KINDS, EvalConfig, evaluate

REPO = Path(__file__).resolve().parents[1]


def main(
    rounds: int = 100,
    kinds: tuple[str, ...] = KINDS,
    rankers: tuple[str, ...] = ("heuristic", "model"),
    mode: str = "arm",
    workers: int = 2,
    seed: int = 0,
    model: Path = DEFAULT_MODEL_FILE,
    out: Path = REPO / "docs" / "eval",
    manifest: Path = DEFAULT_MANIFEST,
    decide: bool = True,
) -> None:
    """Evaluate the heuristic and the trained model; record which one ships as the default.

    Args:
        rounds: rounds per kind and ranker (issue 11: 100).
        kinds: scene kinds.
        rankers: which of ``heuristic`` and ``model`` to run now; the other's summary is
            read from ``out`` (it must be of the same rounds, mode and seed).
        mode: arm or floating.
        workers: local worker processes.
        seed: the eval scenes' seed (0: never used for training).
        model: the model to compare with the heuristic.
        out: where the CSVs, summaries and the gallery go.
        manifest: the default-ranker manifest to write.
        decide: write the manifest (--no-decide: only evaluate).
    """
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    unknown = set(rankers) - {"heuristic", "model"}
    if unknown:
        raise SystemExit(f"--rankers: expected heuristic and/or model, got {sorted(unknown)}")
    success: dict[str, dict[str, float]] = {}
    started = time.perf_counter()
    for kind in kinds:
        for name, ranker in (("heuristic", "heuristic"), ("model", str(model))):
            config = EvalConfig(kind=kind, rounds=rounds, seed=seed, ranker=ranker, mode=mode, workers=workers)
            step = time.perf_counter()
            if name in rankers:
                summary = evaluate(config, out)
            elif not decide:
                continue
            else:
                summary = _recorded(out / f"summary_{config.stem}.json", rounds)
            success.setdefault(kind, {})[name] = float(summary["success_rate"])
            print(json.dumps({"kind": kind, "ranker": name, "success_rate": summary["success_rate"],
                              "declutter_rate": summary.get("declutter_rate"), "attempts": summary["attempts"],
                              "seconds": round(time.perf_counter() - step, 1)}), flush=True)
    if decide:
        shipped = write_manifest(success, model.name, manifest, {"rounds": rounds, "mode": mode, "seed": seed})
        print(json.dumps({"default": shipped.ranker, "reason": shipped.reason,
                          "seconds": round(time.perf_counter() - started, 1)}, indent=2))


def _recorded(path: Path, rounds: int) -> dict:
    """A summary written by an earlier run; it must have ``rounds`` rounds."""
    if not path.is_file():
        raise SystemExit(f"{path}: missing; run this ranker first (--rankers)")
    summary = json.loads(path.read_text())
    if summary.get("rounds") != rounds:
        raise SystemExit(f"{path}: rounds: {summary.get('rounds')}, expected {rounds}")
    return summary


if __name__ == "__main__":
    tyro.cli(main)
