"""Settings of grasp adjustment (seed 004 §4–5): cost weights, search extents, cloud preparation.

The defaults are the seed's figures where it gives them (each marked with its section);
the rest are ours, with the reason beside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Seed 004 §5: the seven features, in the order the weights are given.
COST_TERMS: tuple[str, ...] = (
    "point_cost",
    "normals",
    "symmetry",
    "centroid_error",
    "collision_count",
    "translation_cost",
    "rotation_cost",
)
# One line per term for tables, the CLI and the browser (unit in brackets).
COST_TERM_MEANINGS: dict[str, str] = {
    "point_cost": "(points in the target box)^(1/4) [count^0.25]",
    "normals": "sum over target-box points of 1 - cos^2(2θ - π/2), θ = angle(normal, G_y) [1]",
    "symmetry": "min/max quadrant count in the G_yz plane of space-box points · min(count, 20) [count]",
    "centroid_error": "palm front centre to the centroid of the space-box points [m]",
    "collision_count": "points inside the palm or finger boxes [count]",
    "translation_cost": "squared distance from the initial pose [m²]",
    "rotation_cost": "(φ / (π/2))^10, φ = angle from the initial pose [1]",
}
# Seed 004 §5: "The following weights were used: [-0.01, -0.3, -0.1, 10, 1, 1, 1]".
SEED_WEIGHTS: tuple[float, ...] = (-0.01, -0.3, -0.1, 10.0, 1.0, 1.0, 1.0)
SEARCH_MODES: tuple[str, ...] = ("local", "global")
# The descent's four dimensions (seed 004 §4: x, y, yaw about W_z, and height along W_z).
DIMENSIONS: tuple[str, ...] = ("x", "y", "z", "yaw")


def _positive(owner: str, name: str, value: float, allow_zero: bool = False) -> None:
    ok = value >= 0 if allow_zero else value > 0
    if not (isinstance(value, (int, float)) and np.isfinite(value) and ok):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{owner}.{name}: expected a finite number {bound}, got {value!r}")


@dataclass(frozen=True)
class BoxModelConfig:
    """How the seed's box model is cut from a ``GripperSpec`` (seed 004 Fig. 5). Metres.

    Attributes:
        opening: finger opening of the model, or None for the gripper's ``max_width``
            (the seed's PR2 approaches with the fingers fully open).
        tip_beyond_origin: fingertips lie this far beyond the grasp origin along the approach
            (the Panda's TCP is the pad centre, about 1 cm short of the tips).
        target_front_recess: target box recessed from the fingertips (seed: "recessed in from
            both front and side edges"; 10 mm is our figure).
        target_side_recess: target box recessed from the finger's side edges (along G_x).
        target_half_width: half-extent of the target box along the closing axis, or None for a
            quarter of the opening (seed: "the box is also small").
    """

    opening: float | None = None
    tip_beyond_origin: float = 0.010
    target_front_recess: float = 0.010
    target_side_recess: float = 0.003
    target_half_width: float | None = None

    def __post_init__(self) -> None:
        owner = "BoxModelConfig"
        if self.opening is not None:
            _positive(owner, "opening", self.opening)
        _positive(owner, "tip_beyond_origin", self.tip_beyond_origin, allow_zero=True)
        _positive(owner, "target_front_recess", self.target_front_recess, allow_zero=True)
        _positive(owner, "target_side_recess", self.target_side_recess, allow_zero=True)
        if self.target_half_width is not None:
            _positive(owner, "target_half_width", self.target_half_width)


@dataclass(frozen=True)
class AdjustConfig:
    """One adjustment: the cost, the search and the cloud it runs on.

    Attributes:
        search: ``"local"`` (the intended pose and two 45° offsets) or ``"global"`` (a grid).
        weights: the seven cost weights in ``COST_TERMS`` order (seed 004 §5).
        grid_size: m, cells per side of the global grid (seed 004 §4: m = 5).
        grid_cell: c, the global grid's cell size, m (seed 004 §4: 0.03 m).
        rotation_offset: the rotational perturbation about W_z, rad (seed 004 §4: ±45°).
        brief_steps: n, descent steps every start pose gets (seed 004 §4: n = 2).
        deep_poses: p, starts descended deeply (seed 004 §4: p <= 5).
        max_steps: limit of descent steps per pose (seed 004 §4: 25).
        step_translation: t, m (seed 004 §4: 0.002 m).
        step_rotation: r, rad (seed 004 §4: 0.05 rad).
        steps_each_way: poses tried each way along a dimension (seed 004 §4: 2).
        voxel: the cloud is thinned to one point per voxel of this side, m, so that the
            count-based terms mean the same for a dense near-field view and the head camera
            (ours: 3 mm, about the seed's stereo density at 10–20 cm).
        table_margin: points less than this above the table are the table and dropped, m;
            the seed takes the table height as input (§5).
        table_clearance: a pose whose finger boxes reach below table_z + this is infeasible, m.
        normal_neighbours: neighbours of each point in its PCA normal estimate.
        empty_centroid_error: centroid_error of a pose with no points in its space box, m
            (ours: the finger depth, the largest error a point between the fingers can have).
        box_model: how the box model is cut from the gripper spec.
    """

    search: str = "local"
    weights: tuple[float, ...] = SEED_WEIGHTS
    grid_size: int = 5
    grid_cell: float = 0.03
    rotation_offset: float = float(np.deg2rad(45.0))
    brief_steps: int = 2
    deep_poses: int = 5
    max_steps: int = 25
    step_translation: float = 0.002
    step_rotation: float = 0.05
    steps_each_way: int = 2
    voxel: float = 0.003
    table_margin: float = 0.008
    table_clearance: float = 0.002
    normal_neighbours: int = 12
    empty_centroid_error: float | None = None
    box_model: BoxModelConfig = BoxModelConfig()

    def __post_init__(self) -> None:
        owner = "AdjustConfig"
        if self.search not in SEARCH_MODES:
            raise ValueError(f"{owner}.search: expected one of {SEARCH_MODES}, got {self.search!r}")
        weights = tuple(float(w) for w in self.weights)
        if len(weights) != len(COST_TERMS) or not all(np.isfinite(w) for w in weights):
            raise ValueError(f"{owner}.weights: expected {len(COST_TERMS)} finite numbers, got {self.weights!r}")
        object.__setattr__(self, "weights", weights)
        for name in ("grid_size", "brief_steps", "deep_poses", "max_steps", "steps_each_way", "normal_neighbours"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{owner}.{name}: expected an integer >= 1, got {value!r}")
        if self.normal_neighbours < 3:
            raise ValueError(f"{owner}.normal_neighbours: expected at least 3, got {self.normal_neighbours}")
        for name in ("grid_cell", "step_translation", "step_rotation", "voxel"):
            _positive(owner, name, getattr(self, name))
        for name in ("rotation_offset", "table_margin", "table_clearance"):
            _positive(owner, name, getattr(self, name), allow_zero=True)
        if self.empty_centroid_error is not None:
            _positive(owner, "empty_centroid_error", self.empty_centroid_error, allow_zero=True)
        if not isinstance(self.box_model, BoxModelConfig):
            raise ValueError(f"{owner}.box_model: expected a BoxModelConfig, got {type(self.box_model).__name__}")
