"""Rankers with a scikit-learn-style API, NDCG metrics, persistence and cross-validation.

Public names are re-exported here; the modules are private by convention:

- :mod:`.metrics`: ``dcg_at_k``, ``ndcg_at_k``, ``mean_ndcg_at_k``, ``top1_precision``.
- :mod:`.ndcg_svm`: ``NDCGRankSVM``, the structured NDCG@k ranking SVM (seed 001 §3.5).
- :mod:`.bmrm`: the bundle-method solver.
- :mod:`.pairwise`, :mod:`.pointwise`, :mod:`.heuristic`: the baselines.
- :mod:`.persistence`: ``save_model`` / ``load_model`` (one JSON file, with its
  ``feature_set``) and ``score_grasps`` (a model's columns taken by name).
- :mod:`.cv`: ``leave_one_scene_out`` and its table.
- :mod:`.synthetic`: synthetic data with a known truth, for tests and benchmarks.
"""

from __future__ import annotations

from core.ranking.base import fit_feature_set, model_columns
from core.ranking.bmrm import BMRMResult, bmrm, maximize_simplex_qp
from core.ranking.cv import CVRow, format_cv_table, leave_one_scene_out
from core.ranking.errors import ModelFeatureMismatchError, ModelFormatError, RankingDataError
from core.ranking.heuristic import HeuristicRanker
from core.ranking.metrics import (
    NDCG_K,
    dcg_at_k,
    mean_ndcg_at_k,
    ndcg_at_k,
    ndcg_per_group,
    top1_precision,
)
from core.ranking.ndcg_svm import NDCGRankSVM, loss_augmented_inference
from core.ranking.pairwise import PairwiseRankSVM
from core.ranking.persistence import check_model_features, load_model, save_model, score_grasps
from core.ranking.pointwise import PointwiseRanker
from core.ranking.synthetic import SyntheticRankingConfig, make_ranking_data

__all__ = [
    "NDCG_K",
    "BMRMResult",
    "CVRow",
    "HeuristicRanker",
    "ModelFeatureMismatchError",
    "ModelFormatError",
    "NDCGRankSVM",
    "PairwiseRankSVM",
    "PointwiseRanker",
    "RankingDataError",
    "SyntheticRankingConfig",
    "bmrm",
    "check_model_features",
    "dcg_at_k",
    "fit_feature_set",
    "format_cv_table",
    "leave_one_scene_out",
    "load_model",
    "loss_augmented_inference",
    "make_ranking_data",
    "maximize_simplex_qp",
    "mean_ndcg_at_k",
    "model_columns",
    "ndcg_at_k",
    "ndcg_per_group",
    "save_model",
    "score_grasps",
    "top1_precision",
]
