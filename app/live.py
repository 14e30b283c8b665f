"""The live ranker: an NDCGRankSVM refitted in the background after every N labels (issue 11 §4).

The browser's "After a label: suggested" takes its scores to choose the scene's suggestion
pool, in which :func:`core.ranking.active.diverse_next` picks the candidate to label next. Labeling never waits for a
fit: every ``every``-th label starts one on a daemon thread, on every human and sim
label in the store (as the Train button trains); a label that arrives while a fit runs
asks for one more fit after it. Until the first fit succeeds, the session's own ranker
orders the suggestions.

No viser here: the session calls :meth:`LiveRanker.note_labels` after a write and reads
:attr:`LiveRanker.current`.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.ranking import NDCG_K, NDCGRankSVM
from core.ranking.dataset import TrainingData, training_data_from_arrays

logger = logging.getLogger(__name__)

REFIT_EVERY = 10  # labels between background refits
LIVE_C = 10.0  # NDCGRankSVM's default trade-off (core/ranking/ndcg_svm.py)


@dataclass(frozen=True)
class LiveModel:
    """One fit of the live ranker.

    Attributes:
        model: the fitted NDCGRankSVM (columns by name: ``core.ranking.score_grasps``).
        n_labels: labels it was fitted on.
        n_scenes: scenes those labels come from.
        version: 1 for the first fit, then +1 per fit.
    """

    model: Any
    n_labels: int
    n_scenes: int
    version: int


def fit_live(data: TrainingData) -> Any | None:
    """An NDCGRankSVM on ``data``, or None when no scene has two different labels to order."""
    orderable = any(np.unique(data.y[data.groups == g]).size > 1 for g in np.unique(data.groups))
    if len(data.y) < 2 or not orderable:
        return None
    return NDCGRankSVM(C=LIVE_C, k=NDCG_K).fit(data.X, data.y, data.groups, feature_names=list(data.feature_names))


class LiveRanker:
    """Refits in the background after every ``every`` labels noted.

    Args:
        arrays: returns the store's training arrays (``labeling.training_set.training_arrays``);
            called on the fitting thread.
        every: labels between refits.
        source: names the store in errors.
    """

    def __init__(self, arrays: Callable[[], dict[str, Any]], every: int = REFIT_EVERY, source: str = "labels"):
        if every < 1:
            raise ValueError(f"every: expected at least 1, got {every}")
        self._arrays = arrays
        self.every = every
        self.source = source
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._since = 0
        self._running = False
        self._again = False
        self._current: LiveModel | None = None
        self._fits = 0
        self.last_error = ""

    @property
    def current(self) -> LiveModel | None:
        """The latest successful fit, or None."""
        with self._lock:
            return self._current

    def note_labels(self, n: int = 1) -> bool:
        """Count ``n`` new labels; start a background fit when ``every`` have gathered. True if one started."""
        with self._lock:
            self._since += n
            if self._since < self.every:
                return False
            self._since = 0
            if self._running:
                self._again = True
                return False
            self._running = True
        threading.Thread(target=self._run, name="live-ranker", daemon=True).start()
        return True

    def refit_now(self) -> LiveModel | None:
        """Fit on this thread (what the background thread runs); the new model, or None."""
        try:
            arrays = self._arrays()
            if len(arrays["y"]) < 2:
                return None
            data = training_data_from_arrays(arrays, self.source)
            model = fit_live(data)
        except Exception as exc:
            self.last_error = f"{self.source}: live ranker refit failed: {exc}"
            logger.warning(self.last_error)
            return None
        if model is None:
            return None
        with self._lock:
            self._fits += 1
            self._current = LiveModel(model, len(data.y), int(data.n_groups), self._fits)
            logger.info("live ranker v%d: %d labels in %d scenes", self._fits, len(data.y), data.n_groups)
            return self._current

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until no fit is running (for tests and shutdown); False on timeout."""
        with self._idle:
            return self._idle.wait_for(lambda: not self._running, timeout)

    def _run(self) -> None:
        while True:
            self.refit_now()
            with self._lock:
                if not self._again:
                    self._running = False
                    self._idle.notify_all()
                    return
                self._again = False
