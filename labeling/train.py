"""Training the rankers on every label in a store: the browser's Train button.

`grasplab train STORE` calls the same function. Leave-one-scene-out when there are
enough labeled scenes; otherwise the table says how well each ranker fits the labels.
The chosen model is saved next to the store (or where ``out`` says).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import GraspLabError
from core.ranking import save_model
from core.ranking.cv import CVRow
from core.ranking.dataset import training_data_from_arrays
from core.ranking.metrics import NDCG_K
from core.ranking.selection import ALL_RANKERS, CVMode, TrainReport, select_ranker
from labeling.store import LabelStore
from labeling.training_set import training_arrays

MIN_TRAIN_SCENES = 2  # fewer labeled scenes cannot rank anything across scenes


class TrainingDataError(GraspLabError, ValueError):
    """The labels in the store cannot train a ranker (too few scenes, no label 2)."""


@dataclass(frozen=True)
class StoreTrainingResult:
    """A training run on a store's labels: the shared report and where its model went.

    Attributes:
        report: the :class:`core.ranking.selection.TrainReport` (table, note, best, chosen).
        model_path: where the chosen ranker was saved.
    """

    report: TrainReport
    model_path: Path

    @property
    def rows(self) -> tuple[CVRow, ...]:
        return self.report.rows

    @property
    def cross_validated(self) -> bool:
        return self.report.cross_validated

    @property
    def selected(self) -> str:
        """The ranker that was saved (``report.chosen``)."""
        return self.report.chosen

    @property
    def n_scenes(self) -> int:
        return self.report.n_scenes

    @property
    def n_candidates(self) -> int:
        return self.report.n_candidates

    def table(self) -> str:
        return self.report.table()


def model_path_for(db_path: str | os.PathLike[str]) -> Path:
    """Where the Train button saves its model: ``<store>.model.json`` beside the store."""
    db_path = Path(db_path)
    return db_path.with_name(db_path.stem + ".model.json")


def train_from_store(
    store: LabelStore,
    planner_config: object | None = None,
    scenes_root: Sequence[str | os.PathLike[str]] | None = None,
    out: str | os.PathLike[str] | None = None,
    k: int = NDCG_K,
    progress: Callable[[float], None] | None = None,
    save: str | None = None,
    rankers: Sequence[str] = ALL_RANKERS,
    C: Sequence[float] = (),
    cv: CVMode = "auto",
) -> StoreTrainingResult:
    """Train the rankers on the store's human and sim labels; save the chosen one.

    The table and the choice are :func:`core.ranking.selection.select_ranker`'s:
    leave-one-scene-out from 3 labeled scenes on, else training fit only; ``save``
    picks the ranker to save (default: the best held-out, or ``ndcg`` without
    held-out figures). ``out`` defaults to :func:`model_path_for` the store.

    Raises:
        TrainingDataError: fewer than two labeled scenes, or no candidate labeled 2.
    """
    report = progress or (lambda fraction: None)
    arrays = training_arrays(store, None, planner_config, scenes_root)
    data = training_data_from_arrays(arrays, str(store.path))
    report(0.3)
    n_scenes = data.n_groups
    if n_scenes < MIN_TRAIN_SCENES:
        raise TrainingDataError(
            f"{store.path}: labels: training needs labels in at least {MIN_TRAIN_SCENES} scenes, "
            f"found {n_scenes}; label candidates of another scene"
        )
    if not np.any(data.y == 2):
        raise TrainingDataError(
            f"{store.path}: labels: no candidate is labeled 2 (perfect); a ranker needs examples of good grasps"
        )
    outcome = select_ranker(data, rankers, C, k, save=save, cv=cv)
    report(0.9)
    path = Path(out) if out is not None else model_path_for(store.path)
    save_model(outcome.model, path)
    report(1.0)
    return StoreTrainingResult(report=outcome, model_path=path)
