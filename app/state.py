"""One browser's state, the source of truth its panels render, and pure functions on it (no viser).

The session applies each intent to a ``ClientState`` and then renders the panels from
it; widgets never hold state of their own. The functions below compute selections and
masks from a state without changing it, so each rule is unit-tested without a browser.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.adjust_view import ADJUST_MODES, ADJUST_VIEWS, AdjustedRun, term_options
from app.colormap import UNLABELED
from app.permissions import Access
from app.view_model import (
    BASE_COLOR_OPTIONS,
    FilterState,
    feature_column,
    filter_mask,
)
from core.grasps import GraspSet
from core.scene import Scene

ORDER_MODES = ("score", "quality")  # both walk the shown candidates, best first
DENSITY_OPTIONS = ("300", "1,000", "3,000", "all")  # glyphs drawn: the best by score, and every labeled one
DEFAULT_DENSITY = "300"
ADVANCE_MODES = ("next unlabeled", "suggested", "stay")  # suggested: core.ranking.active (issue 11 §4)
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
    typed_planner: tuple[str, str] | None = None  # the Sample size and Seed boxes as typed, until Re-plan
    ranker: str = "heuristic"
    planner: str = "edge_pairs"  # one of app.planner_choice.PLANNER_OPTIONS
    picking_order: str = ""  # the Planner panel's picking-order text of the last plan (GPA)
    grasps: GraspSet | None = None  # the shown candidates, ranked
    grasps_scene: str | None = None  # the scene they belong to
    plan_generation: int = 0  # a plan that finishes for an older generation is dropped
    # labels of the shown candidates
    labels: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sources: dict[str, str] = field(default_factory=dict)
    # view
    color_by: str = "score"
    filters: FilterState = field(default_factory=FilterState)
    typed_range: tuple[str, str] | None = None  # the Range min and max boxes as typed, until Enter
    mask: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    ranked: npt.NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))  # grasps.order()
    density: str = DEFAULT_DENSITY
    show_frustum: bool = False
    rect_top: str = "top 5"  # CNN rectangles drawn on the Images panel (app.rect_overlay.TOP_OPTIONS)
    order: str = "score"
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
    # grasp adjustment (seed 004; app.adjust_view)
    adjust: str = ADJUST_MODES[0]
    adjust_view: str = ADJUST_VIEWS[0]
    adjusted: AdjustedRun | None = None  # the adjustment of the shown candidates' best
    speed: str = "1x"
    # applied once the next plan of the scene arrives (resume, follow, --select)
    pending_key: str | None = None
    pending_filters: FilterState | None = None
    pending_color_by: str | None = None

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
    return BASE_COLOR_OPTIONS + tuple(state.grasps.feature_names) + term_options(state.adjusted)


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


def rank_order(state: ClientState) -> npt.NDArray[np.intp]:
    """(N,) the shown candidates' rank order by score (``GraspSet.order()``, kept in the state)."""
    if state.grasps is None:
        return np.zeros(0, dtype=np.intp)
    if len(state.ranked) != len(state.grasps):
        state.ranked = state.grasps.order()
    return state.ranked


def suggested_target(state: ClientState, scores: npt.NDArray[np.float64] | None = None) -> int | None:
    """The candidate to label next by "suggested": among the shown, prefilter-OK candidates, the
    k-center step of :func:`core.ranking.active.diverse_next` (the unlabeled one of the scene's
    suggestion pool farthest in feature space from the labeled ones), seeded by the scene's name.

    Args:
        state: the client's state.
        scores: (N,) the live ranker's scores of the shown candidates; None uses the
            session's own ranking (``grasps.scores``).
    """
    from core.grasps import Prefilter
    from core.ranking.active import diverse_next

    if state.grasps is None or len(state.grasps) == 0:
        return None
    grasps = state.grasps
    mask = state.mask if len(state.mask) == len(grasps) else np.ones(len(grasps), dtype=bool)
    eligible = mask & (np.asarray(grasps.prefilter) == Prefilter.OK)
    ranker = grasps.scores if scores is None else scores
    seed = zlib.crc32((state.grasps_scene or "").encode())
    return diverse_next(grasps.features, ranker, state.labels != UNLABELED, eligible, seed)


def walk_order(state: ClientState) -> npt.NDArray[np.intp]:
    """The order next/previous walk: the shown candidates (the filters' mask), best first by
    the ranker's score, or by the planner's own quality."""
    if state.grasps is None:
        return np.zeros(0, dtype=np.intp)
    if state.order == "quality":
        from core.grasps import rank_order as order_by

        order = order_by(state.grasps.quality, state.grasps.prefilter, state.grasps.keys)
    else:
        order = rank_order(state)
    if len(state.mask) != len(state.grasps):
        return order
    return order[state.mask[order]]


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
    """The best unlabeled candidate among the shown ones (in the walk order), or None."""
    order = walk_order(state)
    unlabeled = order[state.labels[order] == UNLABELED]
    return int(unlabeled[0]) if unlabeled.size else None


def likely_next(state: ClientState) -> list[int]:
    """The candidates a labeler will likely select next: the best unlabeled one besides the
    selection (where a label moves on to), then the next and previous in the walk order."""
    order = walk_order(state)
    candidates = []
    unlabeled = order[(state.labels[order] == UNLABELED) & (order != (state.selected if state.selected is not None else -1))]
    if unlabeled.size:
        candidates.append(int(unlabeled[0]))
    for direction in (+1, -1):
        target = step_target(state, direction)
        if target is not None and target not in candidates and target != state.selected:
            candidates.append(target)
    return candidates


def density_limit(density: str) -> int | None:
    """The number of glyphs a density option draws (None: all)."""
    return None if density == "all" else int(density.replace(",", ""))


def drawn_mask(state: ClientState) -> npt.NDArray[np.bool_]:
    """(N,) bool: the shown candidates whose glyphs are drawn: the best ``density`` of them by
    score, and every labeled one."""
    mask = state.mask
    limit = density_limit(state.density)
    if state.grasps is None or limit is None or int(mask.sum()) <= limit:
        return mask.copy()
    order = rank_order(state)
    shown = order[mask[order]]
    drawn = np.zeros_like(mask)
    drawn[shown[:limit]] = True
    drawn |= mask & (state.labels != UNLABELED)
    return drawn


def nothing_shown_reason(state: ClientState) -> str:
    """Why a key press has no candidate to act on."""
    if state.grasps is None:
        return "The candidates are still being planned."
    if len(state.grasps) == 0:
        return "The planner found no candidates in this scene."
    if int(state.mask.sum()) == 0:
        return (
            f"The filters hide all {len(state.grasps):,} candidates: widen Top N, Range or Show "
            "(Filters panel) to label."
        )
    return "Select a candidate first: click a glyph, or press N for the best shown one."


def index_of_key(state: ClientState, key: str | None) -> int | None:
    """The index of ``key`` among the shown candidates, or None."""
    if state.grasps is None or key is None:
        return None
    hits = np.flatnonzero(state.grasps.keys == key)
    return int(hits[0]) if hits.size else None


VIEW_KEY = "view"  # the resume record's filter_state holds the planner and colour settings under this key


def resume_view(state: ClientState) -> dict[str, object]:
    """The planner and view settings a resume restores with the key and the filters."""
    return {
        "sample_size": state.sample_size, "seed": state.seed, "ranker": state.ranker,
        "color_by": state.color_by, "density": state.density,
    }


def drawn_line(state: ClientState, drawn: int) -> str:
    """How many glyphs are drawn of the shown ones, e.g. "drawing 300 (the best and every labeled)"."""
    shown = int(state.mask.sum())
    if drawn >= shown:
        return f"drawing all {shown:,}"
    return f"drawing {drawn:,}: the best by score and every labeled (Glyphs drawn)"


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
