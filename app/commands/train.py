"""`grasplab train`: compare rankers on labeled candidates and save one, as the browser's Train button does."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from core.ranking.selection import TrainReport

logger = logging.getLogger(__name__)

RankerChoice = Literal["ndcg", "pairwise", "pointwise", "heuristic", "all"]
CVChoice = Literal["auto", "loso", "none"]
STORE_SUFFIXES = (".sqlite", ".sqlite3", ".db")


def is_store_path(path: Path) -> bool:
    """A label store (by suffix) rather than an ``.npz`` training file."""
    return path.suffix.lower() in STORE_SUFFIXES


def train(
    data: Path,
    /,
    ranker: RankerChoice = "all",
    C: tuple[float, ...] = (),
    k: int = 10,
    cv: CVChoice = "auto",
    save: str | None = None,
    out: Path | None = None,
    json_output: bool = False,
    scenes_root: tuple[Path, ...] = (),
) -> int:
    """Compare rankers on labeled candidates and save one: the browser's Train button, from the shell.

    Prints one table, a row per ranker: leave-one-scene-out NDCG@k (mean ± std), top-1
    precision and fit time when at least 3 scenes are labeled, otherwise each ranker's fit
    on its own training labels (the line above the table says which). Then it fits the
    chosen ranker on all the labels and saves it. From a label store the model goes beside
    it (``labels.model.json``, which `serve` offers) unless `--out` says otherwise; from an
    .npz only with `--out`.

    Args:
        data: a label store (.sqlite), or an .npz with X, y, groups, keys and feature_names.
        ranker: the ranker to train, or all of them to compare (ndcg is the NDCG@10 ranking SVM).
        C: regularisation trade-off(s); several values form a grid (default: each ranker's own).
        k: the NDCG cut-off (seed 001: 10).
        cv: auto (leave-one-scene-out from 3 labeled scenes on), loso, or none (training fit only).
        save: the table row to save, e.g. pairwise or "ndcg C=10" (default: the best held-out;
            without held-out figures, ndcg).
        out: where to write the model (.json).
        json_output: print the report as JSON instead of text.
        scenes_root: for a store: folders holding its scenes, searched before the shipped scenes.
    """
    from core.ranking import save_model
    from core.ranking.persistence import jsonable
    from core.ranking.selection import ALL_RANKERS, select_ranker

    if k < 1:
        raise ValueError(f"--k: must be a positive integer, got {k}")
    if any(not value > 0 for value in C):
        raise ValueError(f"--C: every value must be > 0, got {list(C)}")
    kinds = ALL_RANKERS if ranker == "all" else (ranker,)
    saved_to: Path | None = None
    if is_store_path(data):
        from app.commands.labels import open_existing_store
        from labeling.train import train_from_store

        with open_existing_store(data) as store:
            result = train_from_store(store, None, list(scenes_root), out, k, save=save, rankers=kinds, C=C, cv=cv)
        report, saved_to = result.report, result.model_path
    else:
        from core.ranking.dataset import load_training_npz

        training = load_training_npz(data)
        report = select_ranker(training, kinds, C, k, save=save, cv=cv, strict=ranker == "heuristic")
        if out is not None:
            save_model(report.model, out)
            saved_to = out
    if saved_to is not None:
        print(f"saved {report.chosen} to {saved_to}", file=sys.stderr)
    summary = report.model.training_summary_  # type: ignore[attr-defined]
    if json_output:
        payload = {"data": str(data), **report.as_dict(), "selected": report.chosen, "cv": report.as_dict()["rows"]}
        payload.update(training_summary=jsonable(summary), out=None if saved_to is None else str(saved_to))
        print(json.dumps(payload, indent=2, allow_nan=False, default=str))
        return 0
    print(format_report(report, save))
    print(
        f"{report.chosen}: training NDCG@{k} {summary['train_ndcg_at_k']:.3f} on "
        f"{summary['n_groups']} scenes, {summary['n_samples']} candidates, fit {summary['fit_seconds']:.2f} s"
    )
    return 0


def format_report(report: TrainReport, save: str | None = None) -> str:
    """The note, the table and the choice, as `grasplab train` prints them."""
    if save is None and report.best is not None:
        why = "the best held-out; pick another with --save"
    elif save is None:
        why = "the default without held-out figures; pick another with --save"
    elif report.best is not None:
        why = f"picked with --save; the best held-out is {report.best}"
    else:
        why = "picked with --save"
    return f"{report.note}\n{report.table()}\nsaving {report.chosen} ({why})"
