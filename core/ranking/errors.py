"""Domain errors of the ranking package: bad training files, bad model files, feature mismatches."""

from __future__ import annotations

from collections.abc import Sequence

from core.errors import FieldError, GraspLabError


class RankingDataError(FieldError):
    """A training-data file (``.npz`` or label store) is missing a field or has a bad one."""


class ModelFormatError(FieldError):
    """A saved ranker model (JSON) is missing a field or has a bad one."""


class ModelFeatureMismatchError(GraspLabError, ValueError):
    """A model was trained on other features (names or order) than the data it is applied to.

    Attributes:
        model_names: the model's feature names, in order.
        data_names: the data's feature names, in order.
        position: index of the first differing name (or the shorter length).
        missing: the model's names the data lacks (when scoring by name).
    """

    def __init__(
        self, model_names: Sequence[str], data_names: Sequence[str], source: str = "model",
        missing: Sequence[str] = (),
    ) -> None:
        self.model_names = tuple(model_names)
        self.data_names = tuple(data_names)
        self.missing = tuple(missing)
        self.position = _first_difference(self.model_names, self.data_names)
        if self.missing:  # scoring by name (core.ranking.base.model_columns): say what is absent
            shown = ", ".join(repr(n) for n in self.missing[:3])
            more = f" and {len(self.missing) - 3} more" if len(self.missing) > 3 else ""
            what = (
                f"the model needs {len(self.missing)} feature(s) the data ({len(self.data_names)} "
                f"columns) lacks: {shown}{more}"
            )
        else:
            at = self.position
            model_name = self.model_names[at] if at < len(self.model_names) else "<none>"
            data_name = self.data_names[at] if at < len(self.data_names) else "<none>"
            what = (
                f"the model was trained on {len(self.model_names)} features but the data has "
                f"{len(self.data_names)}; first difference at position {at}: model has "
                f"{model_name!r}, data has {data_name!r}"
            )
        super().__init__(
            f"{source}: feature_names: {what}. Retrain the model on these features, or compute "
            "the features the model expects."
        )


def _first_difference(a: Sequence[str], b: Sequence[str]) -> int:
    """Index of the first position where ``a`` and ``b`` differ (their common length if none)."""
    for index, (name_a, name_b) in enumerate(zip(a, b)):
        if name_a != name_b:
            return index
    return min(len(a), len(b))
