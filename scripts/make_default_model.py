"""Build the default ranker from scratch (``make model``): scenes, sim labels, hard-example rounds.

Writes ``models/default_ranker.json`` and its card ``models/default_ranker.md``; the
scenes, plans, the label store and the summary stay in ``build/default_model``. See
:mod:`sim.default_model` for the pipeline, the seeds and the label rule. Whether the
model becomes the default is decided by the held-out evaluation (``make eval``,
``scripts/eval_default.py``).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import tyro

from sim.default_model import (
    C_GRID,
    DEFAULT_BUILD_DIR,
    DEFAULT_MODEL_PATH,
    FEATURE_SETS,
    DefaultModelConfig,
    build_default_model,
)

_DEFAULTS = DefaultModelConfig()


def main(
    scenes_per_kind: tuple[int, int, int] = _DEFAULTS.scenes_per_kind,
    top_n: int = _DEFAULTS.top_n,
    random_n: int = _DEFAULTS.random_n,
    rounds: int = _DEFAULTS.rounds,
    picks_top_n: int = _DEFAULTS.picks_top_n,
    picks_spread_n: int = _DEFAULTS.picks_spread_n,
    trials: int = _DEFAULTS.trials,
    workers: int = _DEFAULTS.workers,
    C: tuple[float, ...] = C_GRID,
    feature_sets: tuple[str, ...] = FEATURE_SETS,
    build_dir: Path = DEFAULT_BUILD_DIR,
    out: Path = DEFAULT_MODEL_PATH,
) -> None:
    """Generate training scenes, sim-label them in hard-example rounds, save the model.

    Args:
        scenes_per_kind: single, packed and pile training scenes.
        top_n: seed round, prefilter-OK candidates labeled per scene in heuristic order.
        random_n: seed round, further prefilter-OK candidates per scene drawn at random.
        rounds: hard-example rounds (train, rank, label the model's own top picks, retrain).
        picks_top_n: per round and scene, the model's best unlabeled candidates.
        picks_spread_n: per round and scene, one draw from each of this many rank strata.
        trials: perturbed floating-hand trials per candidate.
        workers: local worker processes.
        C: NDCGRankSVM trade-offs compared each round.
        feature_sets: feature sets compared each round (thesis, thesis+clearance).
        build_dir: working folder (wiped first).
        out: the model JSON (its card is written beside it, .md).
    """
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    config = DefaultModelConfig(
        scenes_per_kind=scenes_per_kind, top_n=top_n, random_n=random_n, rounds=rounds, picks_top_n=picks_top_n,
        picks_spread_n=picks_spread_n, trials=trials, workers=workers, C=C, feature_sets=feature_sets,
        build_dir=build_dir, model_path=out,
    )
    summary = build_default_model(config)
    brief = [{k: r[k] for k in ("round", "ranker", "labels", "top1_success") if k in r} for r in summary["rounds"]]
    print(json.dumps({"model": str(out), "rounds": brief, "seconds": summary["seconds"]}, indent=2))


if __name__ == "__main__":
    tyro.cli(main)
