"""The feature registry: name, group, unit, meaning and indicator bands of the 42 columns.

Seed 001 §3.6.2: the labeling tool showed every human-interpretable feature with a
colour indicator, red for questionable values, yellow for ok ones and green for the
perfect range. ``feature_registry`` derives those bands from the ``GripperSpec``,
the ``FeatureConfig`` and the ``CandidateConfig`` prefilter thresholds, so the
colours always agree with what the planner marks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.candidates import CandidateConfig
from core.features.angle import ANGLE_NAMES, CONTACTS, IMAGES, OPERATORS, PEAKS
from core.features.config import FeatureConfig
from core.features.discontinuity import DISCONTINUITY_NAMES
from core.features.distance import DISTANCE_NAMES
from core.features.height import HEIGHT_NAMES
from core.features.sphere import SPHERE_NAMES
from core.grasps import GripperSpec

FEATURE_NAMES: tuple[str, ...] = (
    ANGLE_NAMES + DISCONTINUITY_NAMES + DISTANCE_NAMES + SPHERE_NAMES + HEIGHT_NAMES
)
FEATURE_GROUPS = ("angle", "discontinuity", "distance", "sphere", "height")
N_FEATURES = len(FEATURE_NAMES)  # 42: 24 angle + 6 discontinuity + 7 distance + 3 sphere + 2 height

# Our choices for the indicator bands (the seed gives none):
SPHERE_GREEN_FRACTION = 1.0 / 3.0  # green up to a third of the collision threshold
REACH_GREEN_FRACTION = 0.8  # green within 80 % of the workspace radius
HEIGHT_GREEN_FACTOR = 2.0  # green from twice the minimum contact height

Band = tuple[tuple[float, float], ...]  # inclusive intervals
RATINGS = ("green", "yellow", "red")


@dataclass(frozen=True)
class FeatureInfo:
    """One feature column.

    Attributes:
        index: column in ``GraspSet.features``.
        name: e.g. ``angle_depth_sobel_c1_peak1``.
        group: angle | discontinuity | distance | sphere | height.
        unit: deg | m | px | count | grey.
        meaning: one line for people.
        interpretable: whether a person can read the value directly (seed 001
            §3.6.2); only those have bands.
        green, yellow: inclusive value intervals of the indicator colours; a value in
            neither is red. Empty for features without bands.
        choice: where the seed is vague, what we chose (empty otherwise).
    """

    index: int
    name: str
    group: str
    unit: str
    meaning: str
    interpretable: bool
    green: Band = ()
    yellow: Band = ()
    choice: str = ""

    @property
    def has_bands(self) -> bool:
        """True when the feature has indicator colours."""
        return bool(self.green or self.yellow)

    def rating(self, value: float) -> str | None:
        """``green`` | ``yellow`` | ``red`` for one value; None without bands. NaN is red."""
        if not self.has_bands:
            return None
        return str(self.ratings(np.array([value]))[0])

    def ratings(self, values: npt.ArrayLike) -> npt.NDArray[np.str_]:
        """(N,) ratings of (N,) values; all ``""`` without bands."""
        values = np.asarray(values, dtype=np.float64).reshape(-1)
        if not self.has_bands:
            return np.full(values.shape, "", dtype="<U6")
        out = np.full(values.shape, "red", dtype="<U6")
        in_yellow = _inside(values, self.yellow)
        in_green = _inside(values, self.green)
        out[in_yellow] = "yellow"
        out[in_green] = "green"
        return out


def _inside(values: npt.NDArray[np.float64], band: Band) -> npt.NDArray[np.bool_]:
    mask = np.zeros(values.shape, dtype=bool)
    for low, high in band:
        mask |= (values >= low) & (values <= high)
    return mask


def _angle_infos(features: FeatureConfig) -> list[tuple]:
    green = ((0.0, features.angle_green_max),)
    yellow = ((0.0, features.angle_yellow_max),)
    choice = (
        f"{features.patch_size}x{features.patch_size} patch centred on the contact "
        f"(rows v-{features.patch_size // 2}..v+{features.patch_size - features.patch_size // 2 - 1}); "
        f"{features.histogram_bins} bins; peak2 = heaviest bin more than "
        f"{features.peak_exclusion_bins} bin(s) from peak1; no peak -> {features.missing_peak_angle} deg"
    )
    rows = []
    for image in IMAGES:
        for operator in OPERATORS:
            for contact in CONTACTS:
                for peak in PEAKS:
                    rank = "most" if peak == "peak1" else "second most"
                    meaning = (
                        f"angle between the {rank} significant {operator} gradient orientation of the "
                        f"{image} patch at {contact} and the contact line, folded to 0-90"
                    )
                    rows.append(("angle", "deg", meaning, True, green, yellow, choice))
    return rows


def _discontinuity_infos(gripper: GripperSpec, features: FeatureConfig) -> list[tuple]:
    sampling = f"{features.line_samples} nearest-pixel samples from c1 to c2, endpoints included"
    d_jump, i_jump = features.depth_jump_threshold, features.intensity_jump_threshold
    return [
        ("discontinuity", "m", "standard deviation of the depth along the contact line", False, (), (),
         sampling),
        ("discontinuity", "m", "depth range (max - min) along the contact line", True,
         ((0.0, d_jump),), ((0.0, gripper.finger_depth),), sampling),
        ("discontinuity", "count", f"depth jumps above {d_jump * 1000:g} mm along the contact line", True,
         ((0.0, 0.0),), ((0.0, 1.0),), f"{sampling}; a jump is |consecutive difference| > {d_jump} m"),
        ("discontinuity", "grey", "standard deviation of the intensity along the contact line", False,
         (), (), sampling),
        ("discontinuity", "grey", "intensity range (max - min) along the contact line", False, (), (),
         sampling),
        ("discontinuity", "count", f"intensity jumps above {i_jump:g} grey levels along the contact line",
         False, (), (), f"{sampling}; a jump is |consecutive difference| > {i_jump} grey levels"),
    ]


def _distance_infos(gripper: GripperSpec, candidates: CandidateConfig) -> list[tuple]:
    green_width = ((max(gripper.min_width, candidates.narrow_width), gripper.max_width),)
    yellow_width = ((gripper.min_width, candidates.max_pair_width),)
    optimal = gripper.optimal_width
    reach = candidates.workspace_radius
    reach_green: Band = ((0.0, REACH_GREEN_FRACTION * reach),) if reach is not None else ()
    reach_yellow: Band = ((0.0, reach),) if reach is not None else ()
    return [
        ("distance", "px", "2D euclidean distance between the contact pixels", False, (), (), ""),
        ("distance", "m", "3D euclidean distance between the contacts (the grasp width)", True,
         green_width, yellow_width, ""),
        ("distance", "px", "2D manhattan distance between the contact pixels", False, (), (), ""),
        ("distance", "m", "3D manhattan distance between the contacts", False, (), (), ""),
        ("distance", "m", f"|3D distance - optimal width {optimal * 1000:g} mm|", True,
         ((0.0, gripper.max_width - optimal),), ((0.0, max(candidates.max_pair_width - optimal, 0.0)),), ""),
        ("distance", "m", "distance from the grasp centre to the robot base", reach is not None,
         reach_green, reach_yellow, ""),
        ("distance", "m", "distance from the grasp centre to the camera", False, (), (), ""),
    ]


def _sphere_infos(gripper: GripperSpec, features: FeatureConfig, candidates: CandidateConfig) -> list[tuple]:
    limit = float(candidates.collision_points)
    green = ((0.0, SPHERE_GREEN_FRACTION * limit),)
    yellow = ((0.0, limit),)
    r, off = features.sphere_radius * 1000, features.sphere_offset * 1000
    return [
        ("sphere", "count", f"cloud points within {r:g} mm of a point {off:g} mm beyond c1", True,
         green, yellow, ""),
        ("sphere", "count", f"cloud points within {r:g} mm of a point {off:g} mm beyond c2", True,
         green, yellow, ""),
        ("sphere", "count",
         f"cloud points within {r:g} mm of the midpoint raised by the finger depth "
         f"({gripper.finger_depth * 1000:g} mm)", True, green, yellow, ""),
    ]


def _height_infos(candidates: CandidateConfig) -> list[tuple]:
    low = candidates.min_contact_height
    green = ((HEIGHT_GREEN_FACTOR * low, np.inf),)
    yellow = ((low, np.inf),)
    return [
        ("height", "m", f"height of {contact} above the table", True, green, yellow, "")
        for contact in CONTACTS
    ]


def feature_registry(
    gripper: GripperSpec | None = None,
    config: FeatureConfig | None = None,
    candidates: CandidateConfig | None = None,
) -> tuple[FeatureInfo, ...]:
    """The 42 :class:`FeatureInfo` records in column order, with bands for this setup."""
    gripper = gripper or GripperSpec()
    config = config or FeatureConfig()
    candidates = candidates or CandidateConfig()
    rows = (
        _angle_infos(config)
        + _discontinuity_infos(gripper, config)
        + _distance_infos(gripper, candidates)
        + _sphere_infos(gripper, config, candidates)
        + _height_infos(candidates)
    )
    return tuple(
        FeatureInfo(index, name, group, unit, meaning, interpretable, green, yellow, choice)
        for index, (name, (group, unit, meaning, interpretable, green, yellow, choice)) in enumerate(
            zip(FEATURE_NAMES, rows, strict=True)
        )
    )


def feature_index(name: str, feature_names: Sequence[str] = FEATURE_NAMES) -> int:
    """Column of a feature name in ``feature_names`` (the 42 by default); ValueError naming it if absent."""
    names = tuple(feature_names)
    try:
        return names.index(name)
    except ValueError:
        raise ValueError(f"feature {name!r}: not one of the {len(names)} feature names") from None


# --------------------------------------------------------------------------- feature sets

# The clearance extension (issue 11; values and bands in core.features.clearance): the
# hand fit of core.hand_fit, kept apart from the thesis's 42.
CLEARANCE_NAMES: tuple[str, ...] = (
    "clearance_finger_c1",
    "clearance_finger_c2",
    "clearance_palm",
    "sweep_points",
    "sweep_points_enlarged",
    "opening",
    "grasp_depth",
)
THESIS = "thesis"
THESIS_CLEARANCE = "thesis+clearance"
FEATURE_SETS: dict[str, tuple[str, ...]] = {
    THESIS: FEATURE_NAMES,
    THESIS_CLEARANCE: FEATURE_NAMES + CLEARANCE_NAMES,
}
DEFAULT_FEATURE_SET = THESIS  # what a model file without ``feature_set`` was trained on


def feature_set_names(feature_set: str) -> tuple[str, ...]:
    """The column names of a feature set, in order; ValueError naming it if unknown."""
    try:
        return FEATURE_SETS[feature_set]
    except KeyError:
        raise ValueError(f"feature_set: expected one of {sorted(FEATURE_SETS)}, got {feature_set!r}") from None


def feature_set_of(feature_names: Sequence[str]) -> str | None:
    """The feature set whose names are exactly ``feature_names`` (in order), else None."""
    names = tuple(str(n) for n in feature_names)
    for name, columns in FEATURE_SETS.items():
        if names == columns:
            return name
    return None


def feature_columns(feature_names: Sequence[str], feature_set: str | Sequence[str]) -> npt.NDArray[np.intp]:
    """Indices of a feature set's columns in a matrix whose columns are ``feature_names``.

    Args:
        feature_names: (F,) the matrix's column names (e.g. ``GraspSet.feature_names``).
        feature_set: a name of ``FEATURE_SETS`` (``thesis`` | ``thesis+clearance``) or
            an explicit sequence of column names.

    Returns:
        (K,) intp indices, in the set's order: ``features[:, idx]`` is the set's matrix.

    Raises:
        ValueError: an unknown set, or a column the matrix lacks (the first few named).
    """
    wanted = feature_set_names(feature_set) if isinstance(feature_set, str) else tuple(feature_set)
    position = {str(name): k for k, name in enumerate(feature_names)}
    missing = [name for name in wanted if name not in position]
    if missing:
        label = feature_set if isinstance(feature_set, str) else f"{len(wanted)} named columns"
        shown = ", ".join(missing[:3]) + (f" and {len(missing) - 3} more" if len(missing) > 3 else "")
        raise ValueError(
            f"feature set {label!r}: {len(missing)} column(s) missing from the {len(position)} given: {shown}"
        )
    return np.array([position[name] for name in wanted], dtype=np.intp)
