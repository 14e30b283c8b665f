"""Save and load fitted rankers as one JSON file (format ``grasplab.ranker/1``).

The file holds everything needed to score new candidates, and to refuse the wrong ones:

.. code-block:: json

    {
      "format": "grasplab.ranker/1",
      "ranker": "ndcg_svm",
      "library_version": "0.1.0",
      "k": 10, "C": 10.0,
      "params": {"C": 10.0, "k": 10, "tol": 0.001, ...},
      "feature_set": "thesis",
      "feature_names": ["angle_depth_sobel_c1_peak1", ...],
      "scaler": {"mean": [...], "scale": [...]},
      "weights": [...],
      "thresholds": [...],
      "training_summary": {"n_samples": 5000, "n_groups": 20, ...}
    }

``feature_set`` names the set of ``core.features.FEATURE_SETS`` the model was trained on
(``thesis``: the 42; ``thesis+clearance``: the 42 and the clearance extension); it is
written when the names are a known set, and a file without it (written before issue 11)
loads with the set its names are, ``thesis`` for every shipped model. A loaded model
scores any data that has its columns, taken by name (:func:`score_grasps`), so a
``thesis`` model scores a plan that also carries the clearance columns.

``weights`` and ``scaler`` apply to linear rankers (``thresholds`` only to the pointwise
one); the heuristic ranker stores only its names. Floats are written with Python's
shortest round-trip repr, so a loaded model gives bit-identical scores. The solver
traces (``gap_history_``) are not saved; their summary figures are in
``training_summary``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from core.features.registry import FEATURE_SETS, feature_set_of
from core.ranking.base import RankerMixin, model_columns
from core.ranking.errors import ModelFeatureMismatchError, ModelFormatError
from core.ranking.heuristic import HeuristicRanker
from core.ranking.ndcg_svm import NDCGRankSVM
from core.ranking.pairwise import PairwiseRankSVM
from core.ranking.pointwise import PointwiseRanker

MODEL_FORMAT = "grasplab.ranker/1"
FALLBACK_VERSION = "0.0.0"  # when the grasplab distribution is not installed
RANKER_KINDS: dict[str, type] = {
    "ndcg_svm": NDCGRankSVM,
    "pairwise": PairwiseRankSVM,
    "pointwise": PointwiseRanker,
    "heuristic": HeuristicRanker,
}
LINEAR_KINDS = ("ndcg_svm", "pairwise", "pointwise")
N_THRESHOLDS = 2


def library_version() -> str:
    """The installed grasplab version, or ``"0.0.0"`` when it is not installed."""
    try:
        return metadata.version("grasplab")
    except metadata.PackageNotFoundError:
        return FALLBACK_VERSION


def ranker_kind(model: object) -> str:
    """The ``ranker`` field for a model instance, e.g. ``"ndcg_svm"``."""
    for kind, cls in RANKER_KINDS.items():
        if type(model) is cls:
            return kind
    raise ValueError(
        f"model: cannot save a {type(model).__name__}; expected one of {sorted(RANKER_KINDS)}"
    )


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays/scalars as lists/numbers and non-finite floats as None."""
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, Mapping):
        return {str(key): jsonable(v) for key, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None  # JSON has no NaN; e.g. a training NDCG over no informative group
    return value


def model_to_dict(model: RankerMixin, feature_names: Sequence[str] | None = None) -> dict[str, Any]:
    """The JSON document of a fitted model (see the module docstring).

    Args:
        model: a fitted NDCGRankSVM, PairwiseRankSVM, PointwiseRanker or HeuristicRanker.
        feature_names: (F,) names, required if the model was fitted without them.
    """
    kind = ranker_kind(model)
    if not hasattr(model, "n_features_in_"):
        raise ValueError(f"model: the {type(model).__name__} is not fitted; call fit first")
    names = getattr(model, "feature_names_in_", None)
    if feature_names is not None:
        if names is not None and list(names) != list(feature_names):
            raise ModelFeatureMismatchError(list(names), list(feature_names), "save_model")
        names = feature_names
    if names is None:
        raise ValueError(
            "feature_names: the model was fitted without feature names; pass feature_names "
            "to fit or to save_model, so a loaded model can check its input columns"
        )
    names = [str(name) for name in names]
    if len(names) != model.n_features_in_:
        raise ValueError(f"feature_names: {len(names)} names for {model.n_features_in_} features")
    params = model.get_params()
    feature_set = getattr(model, "feature_set_", None) or feature_set_of(names)
    if feature_set is not None and tuple(names) != FEATURE_SETS.get(feature_set):
        raise ValueError(
            f"feature_set_: the model's {len(names)} feature names are not the {feature_set!r} set"
        )
    document: dict[str, Any] = {
        "format": MODEL_FORMAT,
        "ranker": kind,
        "library_version": library_version(),
        "k": int(model.k),
        "C": float(params["C"]) if "C" in params else None,
        "params": jsonable(params),
    }
    if feature_set is not None:
        document["feature_set"] = feature_set
    document["feature_names"] = names
    if kind in LINEAR_KINDS:
        document["scaler"] = {
            "mean": jsonable(model.scaler_mean_),
            "scale": jsonable(model.scaler_scale_),
        }
        document["weights"] = jsonable(model.coef_)
    if kind == "pointwise":
        document["thresholds"] = jsonable(model.thresholds_)
    document["training_summary"] = jsonable(getattr(model, "training_summary_", {}))
    return document


def save_model(
    model: RankerMixin, path: str | Path, feature_names: Sequence[str] | None = None
) -> Path:
    """Write a fitted model to ``path`` as JSON (parent folders are created).

    Args:
        model: a fitted ranker.
        path: destination ``.json`` file.
        feature_names: (F,) names if the model was fitted without them.
    Returns:
        the path written.
    """
    document = model_to_dict(model, feature_names)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    try:
        temporary.write_text(json.dumps(document, indent=1, allow_nan=False) + "\n")
        temporary.replace(path)
    finally:
        temporary.unlink(missing_ok=True)
    return path


def _float_list(document: Mapping[str, Any], field: str, length: int, source: str) -> np.ndarray:
    value = document
    for part in field.split("."):
        if not isinstance(value, Mapping) or part not in value:
            raise ModelFormatError(source, field, "missing")
        value = value[part]
    if not isinstance(value, list) or len(value) != length:
        raise ModelFormatError(source, field, f"expected a list of {length} numbers")
    if not all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value
    ):
        raise ModelFormatError(source, field, "expected finite numbers")
    return np.asarray(value, dtype=np.float64)


def model_from_dict(document: Mapping[str, Any], source: str = "model") -> RankerMixin:
    """Rebuild a fitted model from its JSON document; raise ModelFormatError naming the field."""
    if not isinstance(document, Mapping):
        raise ModelFormatError(source, "<root>", "expected a JSON object")
    if document.get("format") != MODEL_FORMAT:
        raise ModelFormatError(
            source, "format", f"expected {MODEL_FORMAT!r}, got {document.get('format')!r}"
        )
    kind = document.get("ranker")
    if kind not in RANKER_KINDS:
        raise ModelFormatError(
            source, "ranker", f"expected one of {sorted(RANKER_KINDS)}, got {kind!r}"
        )
    names = document.get("feature_names")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ModelFormatError(source, "feature_names", "expected a non-empty list of strings")
    if len(set(names)) != len(names):
        raise ModelFormatError(source, "feature_names", "names must be unique")
    feature_set = document.get("feature_set")
    if feature_set is None:
        feature_set = feature_set_of(names)  # files before issue 11: "thesis" for the 42
    elif feature_set not in FEATURE_SETS:
        raise ModelFormatError(source, "feature_set", f"expected one of {sorted(FEATURE_SETS)}, got {feature_set!r}")
    elif tuple(names) != FEATURE_SETS[feature_set]:
        raise ModelFormatError(
            source, "feature_names", f"expected the {len(FEATURE_SETS[feature_set])} names of {feature_set!r}"
        )
    params = document.get("params")
    if not isinstance(params, Mapping):
        raise ModelFormatError(source, "params", "expected an object")
    try:
        model = RANKER_KINDS[kind](**params)
    except TypeError as exc:
        raise ModelFormatError(source, "params", f"not accepted by {kind}: {exc}") from exc
    n_features = len(names)
    model.n_features_in_ = n_features
    model.feature_names_in_ = np.asarray(names, dtype=object)
    if kind in LINEAR_KINDS:
        model.scaler_mean_ = _float_list(document, "scaler.mean", n_features, source)
        model.scaler_scale_ = _float_list(document, "scaler.scale", n_features, source)
        if (model.scaler_scale_ <= 0).any():
            raise ModelFormatError(source, "scaler.scale", "expected positive numbers")
        model.coef_ = _float_list(document, "weights", n_features, source)
    if kind == "pointwise":
        model.thresholds_ = _float_list(document, "thresholds", N_THRESHOLDS, source)
    summary = document.get("training_summary", {})
    model.training_summary_ = dict(summary) if isinstance(summary, Mapping) else {}
    model.library_version_ = str(document.get("library_version", FALLBACK_VERSION))
    model.feature_set_ = feature_set
    return model


def check_model_features(
    model: RankerMixin, feature_names: Sequence[str], source: str = "model"
) -> None:
    """Raise ModelFeatureMismatchError unless every feature of the model is in ``feature_names``.

    Columns are taken by name when scoring (:func:`score_grasps`), so extra columns (the
    clearance set beside a ``thesis`` model) and another order are fine.
    """
    model_columns(model, feature_names, source)


def score_grasps(model: RankerMixin, grasps: Any) -> np.ndarray:
    """(N,) float64 scores of a fitted model on a ``GraspSet``, the model's columns taken by name.

    Args:
        model: a fitted (or loaded) ranker.
        grasps: any record with ``features (N, F)`` and ``feature_names (F,)``.
    Raises:
        ModelFeatureMismatchError: a column the model needs is missing.
    """
    if len(grasps.features) == 0:
        model_columns(model, grasps.feature_names)
        return np.zeros(0, dtype=np.float64)
    return model.score_named(grasps.features, grasps.feature_names)


def load_model(path: str | Path, feature_names: Sequence[str] | None = None) -> RankerMixin:
    """Read a model written by :func:`save_model`.

    Args:
        path: the ``.json`` file.
        feature_names: (F,) the names of the data the model will score; if given and one of
            the model's names is missing from them, ModelFeatureMismatchError is raised
            (extra columns and another order are fine: scoring takes columns by name).
    Returns:
        the fitted ranker.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    try:
        document = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFormatError(str(path), "<json>", f"not valid JSON ({exc})") from exc
    model = model_from_dict(document, str(path))
    if feature_names is not None:
        check_model_features(model, feature_names, str(path))
    return model
