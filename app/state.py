"""One browser's state, the source of truth its panels render, and pure functions on it (no viser).

The session applies each intent to a ``ClientState`` and then renders the panels from
it; widgets never hold state of their own. The functions below compute selections and
masks from a state without changing it, so each rule is unit-tested without a browser.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.colormap import UNLABELED
from app.permissions import Access
from app.view_model import (
    BASE_COLOR_OPTIONS,
    FilterState,
    feature_column,
    filter_mask,
    filtered_order,
)
from core.grasps import GraspSet
from core.scene import Scene

ORDER_MODES = ("score", "filtered")
ADVANCE_MODES = ("next unlabeled", "stay")
FILL_MODES = ("far", "linear", "none")
SIM_MODES = ("arm", "floating")
SPEEDS = ("0.25x", "0.5x", "1x", "2x")
NO_RANGE = "(none)"
MAX_TOP_N = 500
RANGE_STEPS = 200  # slider steps over a feature's range


@dataclass
class DepthView:
    """How the client's depth is filtered for display."""

    filtered: bool = True
    median: bool = True
    fill: str = "far"


@dataclass
class ClientState:
    """Everything one browser sees and has chosen."""

    # scene
    scene_name: str | None = None
    scene: Scene | None = None
    depth_view: DepthView = field(default_factory=DepthView)
    # planner and ranking
    sample_size: int = 10_000
    seed: int = 0
    ranker: str = "heuristic"
    grasps: GraspSet | None = None  # the shown candidates, ranked
    grasps_scene: str | None = None  # the scene they belong to
    plan_generation: int = 0  # a plan that finishes for an older generation is dropped
    # labels of the shown candidates
    labels: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sources: dict[str, str] = field(default_factory=dict)
    # view
    color_by: str = "score"
    filters: FilterState = field(default_factory=FilterState)
    mask: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    order: str = "filtered"
    selected: int | None = None
    # labeling
    labeler: str | None = None
    unlocked: bool = True
    advance: str = ADVANCE_MODES[0]
    # sharing
    follow: bool = True
    # simulation
    sim_mode: str = SIM_MODES[0]
    store_sim: bool = False
    speed: str = "1x"
    # applied once the next plan of the scene arrives (resume, follow, --select)
    pending_key: str | None = None
    pending_filters: FilterState | None = None

    @property
    def access(self) -> Access:
        return Access(unlocked=self.unlocked, labeler=self.labeler)


def selected_key(state: ClientState) -> str | None:
    """The key of the selected candidate, or None."""
    if state.grasps is None or state.selected is None:
        return None
    return str(state.grasps.keys[state.selected])


def color_options(state: ClientState) -> tuple[str, ...]:
    """What colour-by offers for the shown candidates."""
    if state.grasps is None:
        return BASE_COLOR_OPTIONS
    return BASE_COLOR_OPTIONS + tuple(state.grasps.feature_names)


def range_options(state: ClientState) -> tuple[str, ...]:
    """What "Range on" offers."""
    return (NO_RANGE,) if state.grasps is None else (NO_RANGE, *state.grasps.feature_names)


def feature_bounds(grasps: GraspSet | None, feature: str | None) -> tuple[float, float]:
    """(lo, hi) of a feature's finite values (hi > lo), the range slider's extent."""
    if grasps is None or not feature:
        return 0.0, 1.0
    values = feature_column(grasps, feature)
    finite = values[np.isfinite(values)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    return (lo, lo + 1.0) if hi <= lo else (lo, hi)


def compute_mask(state: ClientState) -> npt.NDArray[np.bool_]:
    """(N,) bool: the candidates the state's filters let through."""
    if state.grasps is None:
        return np.zeros(0, dtype=bool)
    return filter_mask(state.grasps, state.labels, state.filters)


def labels_of(
    grasps: GraspSet, records: dict[str, tuple[int, str]]
) -> tuple[npt.NDArray[np.int64], dict[str, str]]:
    """(N,) current labels (-1 unlabeled) of the candidates, and key -> winning source."""
    labels = np.full(len(grasps), UNLABELED, dtype=np.int64)
    sources: dict[str, str] = {}
    if records:
        for i, key in enumerate(grasps.keys.tolist()):
            record = records.get(key)
            if record is not None:
                labels[i] = record[0]
                sources[key] = record[1]
    return labels, sources


def walk_order(state: ClientState) -> npt.NDArray[np.intp]:
    """The order next/previous walk: all by score, or the shown ones by score."""
    if state.grasps is None:
        return np.zeros(0, dtype=np.intp)
    if state.order == "score":
        return state.grasps.order()
    return filtered_order(state.grasps, state.mask)


def step_target(state: ClientState, direction: int) -> int | None:
    """The candidate next (+1) or previous (-1) of the selection in the walk order (wrapping)."""
    order = walk_order(state)
    if len(order) == 0:
        return None
    current = state.selected
    positions = np.flatnonzero(order == current) if current is not None else np.zeros(0)
    if positions.size == 0:
        return int(order[0 if direction > 0 else len(order) - 1])
    return int(order[(int(positions[0]) + direction) % len(order)])


def next_unlabeled_target(state: ClientState) -> int | None:
    """The next unlabeled candidate after the selection in the walk order (else the first)."""
    order = walk_order(state)
    if len(order) == 0:
        return None
    unlabeled = order[state.labels[order] == UNLABELED]
    if unlabeled.size == 0:
        return None
    current = state.selected
    if current is not None:
        positions = np.flatnonzero(order == current)
        if positions.size:
            after = order[int(positions[0]) + 1 :]
            later = after[state.labels[after] == UNLABELED]
            if later.size:
                return int(later[0])
    return int(unlabeled[0])


def index_of_key(state: ClientState, key: str | None) -> int | None:
    """The index of ``key`` among the shown candidates, or None."""
    if state.grasps is None or key is None:
        return None
    hits = np.flatnonzero(state.grasps.keys == key)
    return int(hits[0]) if hits.size else None


def counts_line(state: ClientState) -> str:
    """The progress line: labeled out of shown, by class and by source."""
    if state.grasps is None:
        return ""
    labels = state.labels[state.mask]
    labeled = labels >= 0
    by_class = " · ".join(f"{v}: {(labels == v).sum()}" for v in (0, 1, 2))
    sources: dict[str, int] = {}
    for key in state.grasps.keys[state.mask][labeled].tolist():
        source = state.sources.get(key, "?")
        sources[source] = sources.get(source, 0) + 1
    by_source = " · ".join(f"{s}: {n}" for s, n in sorted(sources.items())) or "none"
    return (
        f"**{int(labeled.sum()):,} of {int(state.mask.sum()):,} shown labeled** — by class {by_class} "
        f"— by source {by_source}"
    )


def progress_percent(state: ClientState) -> float:
    """Labeled share of the shown candidates, in percent."""
    shown = int(state.mask.sum())
    return 100.0 * int((state.labels[state.mask] >= 0).sum()) / max(1, shown)
