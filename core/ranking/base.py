"""The shared part of GraspLab's linear rankers: validation, standardisation, scoring, summary.

A fitted linear ranker scores a candidate as ``<coef_, (x − scaler_mean_) / scaler_scale_>``;
the standardiser is part of the fitted model, so callers pass raw features.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

from core.ranking.metrics import mean_ndcg_at_k
from core.ranking.validation import (
    RankingArrays,
    check_feature_names,
    check_features,
    check_ranking_data,
)

MIN_FEATURE_SCALE = 1e-12  # a feature whose std is below this is constant: it keeps scale 1


class RankerMixin:
    """``score`` = mean NDCG@k over groups, plus the feature-name bookkeeping."""

    k: int

    def decision_function(self, X: npt.ArrayLike) -> npt.NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def score(self, X: npt.ArrayLike, y: npt.ArrayLike, groups: npt.ArrayLike) -> float:
        """Mean NDCG@k over the groups that have a label above 0 (see :mod:`core.ranking.metrics`).

        Args:
            X: (N, F) raw features.
            y: (N,) labels in {0, 1, 2}.
            groups: (N,) group (scene) id per row.
        """
        return mean_ndcg_at_k(y, self.decision_function(X), groups, k=self.k)

    def score_named(self, features: npt.ArrayLike, feature_names: Sequence[str]) -> npt.NDArray[np.float64]:
        """Scores of candidates whose columns are named: the model's columns are taken by name.

        A model trained on the ``thesis`` set therefore scores a ``GraspSet`` that also
        carries the clearance columns, in any column order.

        Args:
            features: (N, F) raw features.
            feature_names: (F,) their names; must include every name the model was fitted on.
        Returns:
            (N,) float scores, higher is better.
        Raises:
            ModelFeatureMismatchError: a column the model needs is missing.
        """
        check_is_fitted(self, "feature_names_in_")
        columns = model_columns(self, feature_names)
        X = np.asarray(features)
        if X.ndim != 2 or X.shape[1] != len(feature_names):
            raise ValueError(f"features: expected shape (N, {len(feature_names)}), got {X.shape}")
        return np.asarray(self.decision_function(X[:, columns].astype(np.float64)), dtype=np.float64)

    def _store_names(self, n_features: int, feature_names: Sequence[str] | None) -> None:
        self.n_features_in_ = n_features
        names = check_feature_names(feature_names, n_features)
        if names is not None:
            self.feature_names_in_ = np.asarray(names, dtype=object)
        elif hasattr(self, "feature_names_in_"):
            del self.feature_names_in_

    def _summarise(self, data: RankingArrays, started: float, **extra: Any) -> None:
        """Set ``training_summary_``: sizes, label counts, training NDCG@k, fit time, extras."""
        seconds = time.perf_counter() - started
        train_scores = self.decision_function(data.X)
        informative = sum(len(np.unique(data.y[rows])) > 1 for rows in data.group_rows())
        self.training_summary_ = {
            "n_samples": len(data.y),
            "n_groups": data.n_groups,
            "n_informative_groups": int(informative),
            "label_counts": {str(v): int((data.y == v).sum()) for v in (0, 1, 2)},
            "train_ndcg_at_k": mean_ndcg_at_k(data.y, train_scores, data.group_index, k=self.k),
            "fit_seconds": round(seconds, 6),
            **extra,
        }


def model_columns(model: Any, feature_names: Sequence[str], source: str = "model") -> npt.NDArray[np.intp]:
    """(F_model,) indices of the model's feature names in ``feature_names``, in the model's order.

    Raises:
        ModelFeatureMismatchError: naming the model's first column the data lacks.
    """
    from core.ranking.errors import ModelFeatureMismatchError

    expected = [str(n) for n in getattr(model, "feature_names_in_", [])]
    position = {str(name): k for k, name in enumerate(feature_names)}
    missing = [name for name in expected if name not in position]
    if missing or not expected:
        raise ModelFeatureMismatchError(expected, [str(n) for n in feature_names], source, missing=missing)
    return np.array([position[name] for name in expected], dtype=np.intp)


def fit_feature_set(
    model: Any,
    features: npt.ArrayLike,
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    feature_names: Sequence[str],
    feature_set: str,
) -> Any:
    """Fit ``model`` on one feature set's columns (taken by name) and record the set.

    Args:
        model: an unfitted ranker (``NDCGRankSVM``, ``PairwiseRankSVM``, ...).
        features: (N, F) raw features named ``feature_names``.
        y: (N,) labels in {0, 1, 2}.
        groups: (N,) scene id per row.
        feature_names: (F,) the columns' names, a superset of the set's.
        feature_set: a name of ``core.features.FEATURE_SETS``.
    Returns:
        the fitted model, with ``feature_set_`` set (saved by ``save_model``).
    """
    from core.features.registry import feature_columns, feature_set_names

    names = feature_set_names(feature_set)
    columns = feature_columns(feature_names, feature_set)
    X = np.asarray(features, dtype=np.float64)[:, columns]
    model.fit(X, y, groups, feature_names=list(names))
    model.feature_set_ = feature_set
    return model


class LinearRanker(RankerMixin, BaseEstimator):
    """Base of the linear rankers; subclasses implement ``_fit_standardised``."""

    k: int

    def fit(
        self,
        X: npt.ArrayLike,
        y: npt.ArrayLike,
        groups: npt.ArrayLike,
        feature_names: Sequence[str] | None = None,
    ) -> LinearRanker:
        """Fit on raw features.

        Args:
            X: (N, F) features.
            y: (N,) labels in {0, 1, 2}.
            groups: (N,) scene id per row; candidates are only compared within a group.
            feature_names: (F,) optional names, stored as ``feature_names_in_`` and saved
                with the model.
        Returns:
            self.
        """
        started = time.perf_counter()
        self._check_params()
        data = check_ranking_data(X, y, groups, feature_names)
        self._store_names(data.X.shape[1], feature_names)
        mean = data.X.mean(axis=0)
        scale = data.X.std(axis=0)
        scale[scale < MIN_FEATURE_SCALE] = 1.0
        self.scaler_mean_, self.scaler_scale_ = mean, scale
        standardised = (data.X - mean) / scale
        extra = self._fit_standardised(standardised, data)
        self._summarise(data, started, **extra)
        return self

    def decision_function(self, X: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Scores of the candidates, higher is better.

        Args:
            X: (N, F) raw features, the columns the model was fitted on.
        Returns:
            (N,) float scores.
        """
        check_is_fitted(self, "coef_")
        names = getattr(self, "feature_names_in_", None)
        X_arr = check_features(X, self.n_features_in_, names)
        return ((X_arr - self.scaler_mean_) / self.scaler_scale_) @ self.coef_

    def _check_params(self) -> None:
        if int(self.k) != self.k or self.k < 1:
            raise ValueError(f"k: expected a positive integer, got {self.k!r}")

    def _fit_standardised(
        self, X: npt.NDArray[np.float64], data: RankingArrays
    ) -> dict[str, Any]:  # pragma: no cover - abstract
        """Set ``coef_`` (and any other learned state) from standardised X; return summary extras."""
        raise NotImplementedError
