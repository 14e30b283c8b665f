"""One browser's controller: it turns the client's intents into service calls and renders.

Widgets hand intents to ``dispatch``; a worker thread applies them one at a time, in
arrival order, under the session's one lock. Every handler ``on_<intent>`` starts with
one ``require(permission)``, then checks the client's values (``app.validate``),
changes the ``ClientState`` and renders the panels from it. Slow work (planning,
training, simulation) runs in a job thread whose result comes back through the same
queue, so it is applied in order too. Other sessions are told of changes through the
hub's events, which arrive through the queue as well.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
import uuid
from collections.abc import Callable

import numpy as np
import viser

from app import intents as i
from app import validate
from app.adjust_view import (
    ADJUST_MODES,
    ADJUST_VIEWS,
    VIEW_HAND,
    VIEW_SCENE,
    AdjustedRun,
    adjust_keys,
    best_keys,
    colour_set,
)
from app.centre_point_view import centre_point_parts
from app.config import ServeConfig
from app.events import (
    Event,
    Hub,
    LabelsChanged,
    ModelsChanged,
    PresenterChanged,
    ReplayShared,
    ViewShared,
)
from app.intents import Intent
from app.panels.adjust import AdjustPanel
from app.panels.candidates import CandidatesLayer
from app.panels.centre_point import CentrePointOverlay
from app.panels.inspection import InspectionPanel, range_texts
from app.panels.inspector import InspectorPanel
from app.panels.labeling import LabelingPanel
from app.panels.scene import ScenePanel
from app.panels.sim import SimPanel
from app.permissions import Permission, Refused, TokenGate, check_labeler_name, refusal
from app.planner_choice import PLANNER_OPTIONS
from app.records import TRAIN_SAVE_BEST, TRAIN_SAVE_OPTIONS
from app.rect_overlay import TOP_OPTIONS as RECT_TOP_OPTIONS
from app.services import Services
from app.state import (
    ADVANCE_MODES,
    DENSITY_OPTIONS,
    FILL_MODES,
    MAX_TOP_N,
    NO_RANGE,
    ORDER_MODES,
    SIM_MODES,
    SPEEDS,
    VIEW_KEY,
    ClientState,
    DepthView,
    color_options,
    compute_mask,
    counts_line,
    drawn_mask,
    feature_bounds,
    index_of_key,
    labels_of,
    likely_next,
    next_unlabeled_target,
    nothing_shown_reason,
    progress_percent,
    range_options,
    resume_view,
    selected_key,
    step_target,
    suggested_target,
)
from app.view_model import LABEL_FILTERS, FilterState, candidate_colors
from core.errors import GraspLabError
from core.grasps import GraspSet
from core.planners.adjust import TERM_UNITS
from core.planners.gpa import candidate_kinds

logger = logging.getLogger("grasplab.app")
MAX_PENDING = 256  # intents queued per client; beyond this a flood is dropped
RESUME_SAVE_S = 0.5  # s: where a labeler left off is written at most this often (when idle)
SELECTION_RADIUS = 0.12  # m framed around the selected candidate ("Frame selection")
REPLAY_RADIUS = 0.25  # m framed around the grasp during a replay (hand and object)
REPLAY_LIFT_CENTRE = 0.07  # m above the grasp: the middle of the lift (sim.execute lifts 15 cm)
USER_ERRORS = (GraspLabError, ValueError, FileNotFoundError, PermissionError, TimeoutError)
NOTICE_SECONDS = 6.0
ERROR_SECONDS = 12.0
TITLES = {  # notification title of a failed intent
    i.OpenScene: "Could not open the scene",
    i.Replan: "Planner failed",
    i.SetRanker: "Could not rank",
    i.SetPlanner: "Planner failed",
    i.SetColorBy: "Could not colour",
    i.JumpToKey: "Could not jump",
    i.Label: "Could not label",
    i.ClearLabel: "Could not clear",
    i.Undo: "Could not undo",
    i.Redo: "Could not redo",
    i.Prelabel: "Could not pre-label",
    i.Train: "Training failed",
    i.SignIn: "Could not set the labeler",
    i.SubmitToken: "Not unlocked",
    i.SetPresent: "Could not present",
    i.RunSim: "Simulation failed",
}


def typed_texts(first: object, second: object) -> tuple[str, str] | None:
    """Two boxes' texts as typed, kept until they are applied (None unless both are text)."""
    return (first, second) if isinstance(first, str) and isinstance(second, str) else None


class Session:
    """The controller of one connected browser."""

    def __init__(self, client: viser.ClientHandle, services: Services, hub: Hub, gate: TokenGate, config: ServeConfig) -> None:
        self.client = client
        self.services = services
        self.hub = hub
        self.gate = gate
        self.config = config
        self.session_id = f"client-{client.client_id}-{uuid.uuid4().hex[:8]}"
        defaults = services.planner_defaults
        self.state = ClientState(
            sample_size=defaults.sample_size, seed=defaults.seed, ranker=services.default_ranker,
            unlocked=not gate.required,
        )
        self._lock = threading.RLock()
        self._queue: queue.Queue[object] = queue.Queue()  # its unfinished_tasks counts items queued or being applied
        self._pending = 0  # client intents queued and not yet applied
        self._pending_lock = threading.Lock()
        self._closed = False
        self._closed_event = threading.Event()  # set once close() has finished
        self._planning = False
        self._simulating = False
        self._resume_dirty = False  # where the labeler left off changed and is not yet written
        self._resume_saved_at = 0.0
        self._resume_timer: threading.Timer | None = None
        self._drawn: np.ndarray | None = None  # (N,) bool, the glyphs drawn
        self._plot_key: str | None = None  # the selection whose plots are due; one callback queued for it
        self._presenting = False  # this client presented when last told
        self.labeling = LabelingPanel(client, self.dispatch, token_box=gate.required)
        self.scene_panel = ScenePanel(client, self.dispatch, services.catalog.names(), services.default_scene)
        self.inspection = InspectionPanel(client, self.dispatch, self.state, services.bounds, services.ranker_names())
        self.candidates = CandidatesLayer(client, self.dispatch)
        self.inspector = InspectorPanel(client)
        self.sim = SimPanel(client, self.dispatch)
        self.adjust = AdjustPanel(client, self.dispatch)
        self.centre_point = CentrePointOverlay(client)
        self._adjust_generation = 0
        self.labeling.bind_hotkeys()
        self._worker = threading.Thread(target=self._run, name=f"grasplab-session-{client.client_id}", daemon=True)

    @property
    def client_id(self) -> int:
        return self.client.client_id

    # ------------------------------------------------------------------ queue

    def dispatch(self, intent: Intent) -> None:
        """Queue a client intent (called on viser's event loop: never blocks; a flood is dropped)."""
        with self._pending_lock:
            full = self._pending >= MAX_PENDING
            if not full:
                self._pending += 1
                self._queue.put(intent)
        if full:
            logger.warning("client %d: %d intents pending; dropped %s", self.client_id, MAX_PENDING, type(intent).__name__)

    def notify(self, event: Event) -> None:
        """Queue an event from the hub."""
        self._queue.put(event)

    def _later(self, action: Callable[[], None]) -> None:
        """Queue the completion of a job (applied in order, under the lock)."""
        self._queue.put(action)

    def start(self) -> None:
        """Open the start scene (or the presenter's) and ask who is labeling."""
        self._worker.start()
        self._later(self._open_start_scene)

    def close(self) -> None:
        """The client has gone: write where the labeler left off, stop the worker, drop references."""
        self._closed = True
        self._queue.put(None)
        if self._resume_timer is not None:
            self._resume_timer.cancel()
        try:
            with self._lock:  # after the job being applied, which may have started a replay
                self.sim.close()
                try:
                    self._write_resume()
                except Exception:  # the store may be closing with the server
                    logger.debug("could not save the resume of client %d", self.client_id, exc_info=True)
                self.candidates.close()
                self.labeling.close()
                self.state = ClientState()
        finally:
            self._closed_event.set()

    def wait_closed(self, timeout: float) -> bool:
        """Block until ``close`` has finished (True), or ``timeout`` seconds have passed (False)."""
        return self._closed_event.wait(timeout)

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if isinstance(item, Intent):
                with self._pending_lock:
                    self._pending -= 1
            if item is None or self._closed:
                return
            with self._lock:
                if self._closed:
                    return
                try:
                    self._apply(item)
                    if self._resume_dirty and self._queue.empty():
                        self._idle_resume()
                finally:
                    self._queue.task_done()

    def idle(self) -> bool:
        """Nothing is queued and nothing is being applied (an item taken off the queue counts
        until it has been applied)."""
        return self._queue.unfinished_tasks == 0

    def _apply(self, item: object) -> None:
        title = TITLES.get(type(item), "Could not do that")  # type: ignore[arg-type]
        try:
            if isinstance(item, Intent):
                getattr(self, item.handler_name())(item)
            elif isinstance(item, Event):
                self._on_event(item)
            else:
                item()  # type: ignore[operator]
        except Refused as refused:
            logger.warning("client %d: %s", self.client_id, refused)
            self._notify(refused.title, str(refused), "yellow", NOTICE_SECONDS)
            self._render_controls()
        except validate.Rejected as rejected:  # a value outside the widget's offer: say so, keep the state
            logger.info("client %d: %s", self.client_id, rejected)
            self._notify("Not applied", str(rejected), "yellow", NOTICE_SECONDS)
            self._render_controls()
        except USER_ERRORS as exc:
            logger.warning("%s: %s", title, exc)
            self._notify(title, str(exc) or type(exc).__name__, "red", ERROR_SECONDS)
            self._render_controls()
        except Exception as exc:
            logger.exception("%s failed", title)
            self._notify(title, str(exc) or type(exc).__name__, "red", ERROR_SECONDS)
            self._render_controls()

    def _notify(self, title: str, body: str, color: str | None = None, seconds: float = NOTICE_SECONDS) -> None:
        try:
            self.client.add_notification(title, body, color=color, auto_close_seconds=seconds)  # type: ignore[arg-type]
        except Exception:  # the client may have gone
            logger.debug("could not notify client %d", self.client_id)

    # ------------------------------------------------------------------ permission

    def require(self, permission: Permission, action: str) -> None:
        """Refuse ``action`` unless this client has ``permission`` (raises Refused)."""
        problem = refusal(permission, self.state.access, action)
        if problem is not None:
            raise problem

    def _may(self, permission: Permission) -> bool:
        return refusal(permission, self.state.access, "") is None

    # ------------------------------------------------------------------ rendering

    def _render_controls(self) -> None:
        """Set every control from the state (after a refused or failed intent, say)."""
        state = self.state
        self.scene_panel.render(state)
        self._render_planner()
        if state.grasps is not None:
            self.inspection.render_options(state, feature_bounds(state.grasps, state.filters.range_feature))
        self.inspection.render_filters(state)
        self.inspection.render_key(selected_key(state))
        self._render_labeling()
        self.sim.render(state)
        self.adjust.render(state)

    def _render_labeling(self) -> None:
        self.labeling.render(self.state, self._may(Permission.LABEL), self._may(Permission.TRAIN))
        self._render_sharing()

    def _render_sharing(self) -> None:
        presenter = self.hub.presenter
        self.labeling.render_sharing(presenter == self.client_id, presenter is not None, self.state.follow)

    def _render_progress(self) -> None:
        if self.state.grasps is not None:
            self.labeling.render_progress(progress_percent(self.state), counts_line(self.state))

    def _render_count(self) -> None:
        drawn = self._drawn
        self.inspection.render_count(self.state, int(drawn.sum()) if drawn is not None else None)

    def _recolor(self) -> None:
        state = self.state
        if state.grasps is None:
            return
        colors, legend = candidate_colors(colour_set(state.grasps, state.adjusted), state.labels, state.color_by, self._units)
        self.candidates.set_colors(colors)
        self.client.flush()
        self.inspection.render_legend(legend)

    def _refilter(self) -> None:
        state = self.state
        if state.grasps is None:
            return
        state.mask = compute_mask(state)
        self._redraw()
        self.client.flush()
        self._render_count()
        self._render_progress()
        self._save_resume()

    def _redraw(self) -> None:
        """Draw the glyphs the filters and the density let through (sends only a change)."""
        state = self.state
        if state.grasps is None:
            return
        self._drawn = drawn_mask(state)
        self.candidates.set_drawn(state.grasps, self._drawn)

    # ------------------------------------------------------------------ scene

    def _open_start_scene(self) -> None:
        view = self.hub.presenter_view
        if self.config.select is not None:
            self.state.pending_key = self.config.select
        try:
            if view is not None and view.scene is not None:
                self.state.pending_key = view.key
                self._open(view.scene)
            else:
                self._open(self.services.default_scene)
        finally:
            self._render_labeling()
            self.labeling.ask_labeler(self.state.labeler, self.gate.required)

    def on_open_scene(self, intent: i.OpenScene) -> None:
        self.require(Permission.VIEW, "Open scene")
        name = self.services.catalog.check(intent.name)
        if name != self.state.scene_name:
            self.state.pending_key = None
            self.state.pending_filters = None
            self._open(name)

    def _open(self, name: str) -> None:
        """Show a catalogue scene and plan it; on failure the state stays as it was."""
        scene = self.services.catalog.load(name)
        state = self.state
        state.scene, state.scene_name = scene, name
        state.grasps, state.grasps_scene, state.selected = None, None, None
        state.labels = np.zeros(0, dtype=np.int64)
        state.mask = np.zeros(0, dtype=bool)
        self._drawn = None
        self.candidates.clear_selected()
        self.inspector.clear()
        self.inspection.render_key(None)  # a key of the previous scene means nothing here
        self.scene_panel.render(state)
        self._refresh_depth(frame_camera=True)
        self._plan()
        self._share_view()

    def _refresh_depth(self, frame_camera: bool = False) -> None:
        from core.depth import DepthFilterConfig, filter_depth

        scene, view = self.state.scene, self.state.depth_view
        if scene is None:
            return
        if view.filtered:
            depth = filter_depth(scene.depth, DepthFilterConfig(median=view.median, fill=view.fill)).depth
        else:
            depth = scene.depth
        self.scene_panel.show_scene(scene, depth, self.config.style, frame_camera, self.state.show_frustum)

    def on_set_depth_filtered(self, intent: i.SetDepthFiltered) -> None:
        self.require(Permission.VIEW, "Filter the depth")
        self.state.depth_view = DepthView(
            validate.flag(intent.value, "Filtered depth"), self.state.depth_view.median, self.state.depth_view.fill
        )
        self._refresh_depth()

    def on_set_median(self, intent: i.SetMedian) -> None:
        self.require(Permission.VIEW, "Filter the depth")
        view = self.state.depth_view
        self.state.depth_view = DepthView(view.filtered, validate.flag(intent.value, "Median 7×7"), view.fill)
        self._refresh_depth()

    def on_set_fill(self, intent: i.SetFill) -> None:
        self.require(Permission.VIEW, "Filter the depth")
        view = self.state.depth_view
        self.state.depth_view = DepthView(view.filtered, view.median, validate.choice(intent.value, FILL_MODES, "Hole fill"))
        self._refresh_depth()

    def on_set_show_frustum(self, intent: i.SetShowFrustum) -> None:
        self.require(Permission.VIEW, "Camera frustum")
        self.state.show_frustum = validate.flag(intent.value, "Camera frustum")
        self.scene_panel.render(self.state)
        self.client.flush()

    def on_set_rect_top(self, intent: i.SetRectTop) -> None:
        self.require(Permission.VIEW, "CNN rectangles")
        self.state.rect_top = validate.choice(intent.value, RECT_TOP_OPTIONS, "CNN rectangles")
        self._show_rectangles()

    def _show_rectangles(self) -> None:
        """The CNN's rectangles on the Images panel, beside the scene's labeled ones (hidden for other planners)."""
        state = self.state
        cnn = state.grasps is not None and state.grasps.planner == "cnn" and state.grasps_scene is not None
        self.scene_panel.show_rectangles(state, self.services.catalog.path(state.grasps_scene) if cnn else None)

    def on_frame_objects(self, intent: i.FrameObjects) -> None:
        self.require(Permission.VIEW, "Frame objects")
        if self.state.scene is not None:
            self.scene_panel.frame_objects(self.state.scene)

    def on_frame_selection(self, intent: i.FrameSelection) -> None:
        self.require(Permission.VIEW, "Frame selection")
        state = self.state
        if state.scene is None or state.grasps is None or state.selected is None:
            self._notify("Nothing selected", nothing_shown_reason(state), None, 4.0)
            return
        self.scene_panel.frame_point(state.scene, state.grasps.T_world_grasp[state.selected, :3, 3], SELECTION_RADIUS)

    # ------------------------------------------------------------------ planning and ranking

    def _typed_planner(self, intent: i.Replan) -> tuple[int, int]:
        """The sample size and seed typed in the boxes (Rejected, with the allowed range, if not)."""
        bounds, state = self.services.bounds, self.state
        sample_size, seed = state.sample_size, state.seed
        if intent.sample_size is not None:
            sample_size = int(validate.typed_number(
                intent.sample_size, bounds.min_sample_size, bounds.max_sample_size, "Sample size", kept=state.sample_size
            ))
        if intent.seed is not None:
            seed = int(validate.typed_number(intent.seed, 0, bounds.max_seed, "Seed", kept=state.seed))
        return sample_size, seed

    def on_replan(self, intent: i.Replan) -> None:
        self.state.typed_planner = None  # applied, or refused: the boxes show the state's settings again
        wanted = self._replan_wanted(intent)
        self.require(Permission.PLAN if wanted is not None and not self._at_defaults(wanted) else Permission.VIEW, "Re-plan")
        self.state.sample_size, self.state.seed = self._typed_planner(intent)  # a refused value: a notice, no plan
        if self._planning:
            self._notify("Planner busy", "A planner run is already in progress.", "yellow", 5.0)
            return
        self.state.pending_key = selected_key(self.state) if self.state.pending_key is None else self.state.pending_key
        self._plan()

    def on_type_planner(self, intent: i.TypePlanner) -> None:
        """Keep the typed sample size and seed (until Re-plan) and echo them under Re-plan (a refused
        value: no echo; Re-plan says why). Kept, they survive any re-render of the boxes before Re-plan."""
        self.require(Permission.VIEW, "Planner settings")
        self.state.typed_planner = typed_texts(intent.sample_size, intent.seed)
        self.inspection.render_plan_note(self.state, self._typed_wanted())

    def _typed_wanted(self) -> tuple[int, int] | None:
        """What a Re-plan would plan at from the typed boxes (None: nothing typed, or refused)."""
        typed = self.state.typed_planner
        return None if typed is None else self._replan_wanted(i.Replan(*typed))

    def _render_planner(self) -> None:
        self.inspection.render_planner(self.state, self.services.ranker_names(), self._typed_wanted())

    def _replan_wanted(self, intent: i.Replan) -> tuple[int, int] | None:
        """The (sample size, seed) a Re-plan asks for, or None when a typed value is refused."""
        try:
            return self._typed_planner(intent)
        except validate.Rejected:
            return None

    def _at_defaults(self, settings: tuple[int, int]) -> bool:
        defaults = self.services.planner_defaults
        return settings == (defaults.sample_size, defaults.seed)

    def _plan(self) -> None:
        """Plan the state's scene in a job thread; the newest request wins."""
        state = self.state
        if state.scene_name is None:
            return
        state.plan_generation += 1
        generation, name = state.plan_generation, state.scene_name
        sample_size, seed, ranker, planner = state.sample_size, state.seed, state.ranker, state.planner
        self._planning = True
        self.inspection.progress(0.0)

        def report(fraction: float, _message: str = "") -> None:
            if generation == self.state.plan_generation:
                self.inspection.progress(100.0 * fraction)

        def work() -> None:
            try:
                grasps = self.services.rank(self.services.plan(name, sample_size, seed, progress=report, planner=planner), ranker)
            except Exception as exc:
                failure = exc
                self._later(lambda: self._plan_failed(generation, failure))
                return
            self._later(lambda: self._plan_done(generation, name, grasps))

        threading.Thread(target=work, name="grasplab-plan", daemon=True).start()

    def _plan_failed(self, generation: int, exc: Exception) -> None:
        if generation != self.state.plan_generation:
            return
        self._planning = False
        self.inspection.progress(None)
        raise exc

    def _plan_done(self, generation: int, name: str, grasps: GraspSet) -> None:
        if generation != self.state.plan_generation or name != self.state.scene_name:
            return
        self._planning = False
        self.inspection.progress(None)
        key, self.state.pending_key = self.state.pending_key, None
        logger.info("plan: %s sample %d seed %d: %d candidates", name, self.state.sample_size, self.state.seed, len(grasps))
        self.state.picking_order = self.services.picking_order(name, grasps.planner)
        self.centre_point.clear()
        self._show_grasps(grasps, key)
        self._adjust()

    def _show_grasps(self, grasps: GraspSet, key: str | None) -> None:
        """Draw a (re)ranked run: rebuild the glyph node once, colour and filter it, select ``key``."""
        state = self.state
        state.grasps, state.grasps_scene, state.selected = grasps, state.scene_name, None
        state.ranked = grasps.order()
        state.labels, state.sources = labels_of(grasps, self.services.label_records(state.scene_name))
        if state.pending_color_by is not None:
            state.color_by, state.pending_color_by = state.pending_color_by, None
        if state.color_by not in color_options(state):
            state.color_by = "score"
        if state.pending_filters is not None:
            self._set_filters(state.pending_filters)
            state.pending_filters = None
        elif state.filters.range_feature is not None and state.filters.range_feature not in grasps.feature_names:
            state.filters = FilterState(state.filters.top_n, None, labels=state.filters.labels,
                                        hide_prefiltered=state.filters.hide_prefiltered)
        state.mask = compute_mask(state)
        self._drawn = drawn_mask(state)
        colors, legend = candidate_colors(colour_set(grasps, state.adjusted), state.labels, state.color_by, self._units)
        self.candidates.show(grasps, colors, self._drawn)
        self._render_planner()
        self.inspection.render_options(state, feature_bounds(grasps, state.filters.range_feature))
        self.inspection.render_filters(state)
        self.inspection.render_legend(legend)
        self._render_count()
        self.inspection.render_key(None)
        self.inspector.clear()
        self._render_progress()
        self._show_rectangles()
        index = index_of_key(state, key)
        if index is not None:
            self._select(index, share=False)
        self.client.flush()

    def _set_filters(self, wanted: FilterState) -> None:
        """Take filters from a stored state, keeping only what this run offers."""
        state = self.state
        top_n = min(max(0, int(wanted.top_n)), MAX_TOP_N)
        labels = wanted.labels if wanted.labels in LABEL_FILTERS else "all"
        filters = FilterState(top_n=top_n, labels=labels, hide_prefiltered=bool(wanted.hide_prefiltered))
        if state.grasps is not None and wanted.range_feature in state.grasps.feature_names:
            lo, hi = feature_bounds(state.grasps, wanted.range_feature)
            filters.range_feature = wanted.range_feature
            filters.range_lo = max(lo, wanted.range_lo) if np.isfinite(wanted.range_lo) else lo
            filters.range_hi = min(hi, wanted.range_hi) if np.isfinite(wanted.range_hi) else hi
        state.filters = filters

    def on_set_planner(self, intent: i.SetPlanner) -> None:
        self.require(Permission.VIEW, "Planner")
        planner = validate.choice(intent.name, PLANNER_OPTIONS, "Planner")
        if self._planning:
            self._render_planner()
            self._notify("Planner busy", "A planner run is already in progress.", "yellow", 5.0)
            return
        self.state.planner = planner
        self._plan()

    def on_set_ranker(self, intent: i.SetRanker) -> None:
        self.require(Permission.VIEW, "Rank")
        self.state.ranker = validate.choice(intent.name, self.services.ranker_names(), "Ranker")
        self._rescore()

    def _rescore(self) -> None:
        state = self.state
        if state.grasps is None:
            return
        self._show_grasps(self.services.rank(state.grasps, state.ranker), selected_key(state))

    # ------------------------------------------------------------------ colour and filters

    def on_set_color_by(self, intent: i.SetColorBy) -> None:
        self.require(Permission.VIEW, "Colour")
        self.state.color_by = validate.choice(intent.name, color_options(self.state), "Colour by")
        self._recolor()

    def on_set_top_n(self, intent: i.SetTopN) -> None:
        self.require(Permission.VIEW, "Filter")
        filters = self.state.filters
        try:
            top_n = int(validate.typed_number(intent.value, 0, MAX_TOP_N, "Top N", kept=filters.top_n))
        except validate.Rejected as rejected:
            if not intent.submitted and not validate.is_number(intent.value):
                return  # still typing ("", "-"): only Enter reports text that is not a number
            raise rejected
        if top_n != filters.top_n:
            filters.top_n = top_n
            self._refilter()

    def on_type_range(self, intent: i.TypeRange) -> None:
        """Keep the typed Range min and max until Enter, so a re-render of the filters (another
        labeler's label, say) does not put the thumbs' values back under the typing."""
        self.require(Permission.VIEW, "Filter")
        texts = typed_texts(intent.lo, intent.hi)
        self.state.typed_range = texts if self.state.filters.range_feature is not None else None

    def on_set_range_typed(self, intent: i.SetRangeTyped) -> None:
        self.state.typed_range = None  # applied, or refused: the boxes show the thumbs' values again
        self.require(Permission.VIEW, "Filter")
        filters = self.state.filters
        if filters.range_feature is None:
            raise validate.Rejected("Range: choose a feature in Range on first")
        lo, hi = feature_bounds(self.state.grasps, filters.range_feature)
        thumbs = (max(lo, filters.range_lo), min(hi, filters.range_hi))
        shown = range_texts(*thumbs)
        # A box left as shown keeps its thumb exactly: its 4 significant digits can round past the bound
        # ("0.0632" for a max of 0.0631974), which used to refuse the Enter after typing only the other box.
        low = thumbs[0] if intent.lo == shown[0] else validate.typed_number(
            intent.lo, lo, hi, "Range min", kept=filters.range_lo, whole=False)
        high = thumbs[1] if intent.hi == shown[1] else validate.typed_number(
            intent.hi, lo, hi, "Range max", kept=filters.range_hi, whole=False)
        if low > high:
            raise validate.Rejected(f"Range: min {low:.4g} is above max {high:.4g}; nothing changed")
        filters.range_lo, filters.range_hi = float(low), float(high)
        self.inspection.render_filters(self.state)
        self._refilter()

    def on_set_density(self, intent: i.SetDensity) -> None:
        self.require(Permission.VIEW, "Glyphs drawn")
        self.state.density = validate.choice(intent.value, DENSITY_OPTIONS, "Glyphs drawn")
        self._redraw()
        self.client.flush()
        self._render_count()
        self._save_resume()

    def on_set_range_feature(self, intent: i.SetRangeFeature) -> None:
        self.require(Permission.VIEW, "Filter")
        self.state.typed_range = None
        name = validate.choice(intent.name, range_options(self.state), "Range on")
        filters = self.state.filters
        if name == NO_RANGE:
            filters.range_feature, filters.range_lo, filters.range_hi = None, -np.inf, np.inf
        else:
            filters.range_feature = name
            filters.range_lo, filters.range_hi = feature_bounds(self.state.grasps, name)
        self.inspection.render_options(self.state, feature_bounds(self.state.grasps, filters.range_feature))
        self.inspection.render_filters(self.state)
        self._refilter()

    def on_set_range(self, intent: i.SetRange) -> None:
        self.require(Permission.VIEW, "Filter")
        self.state.typed_range = None  # the thumbs moved: the boxes follow them
        filters = self.state.filters
        if filters.range_feature is None:
            raise validate.Rejected("Range: choose a feature in Range on first")
        lo, hi = feature_bounds(self.state.grasps, filters.range_feature)
        filters.range_lo, filters.range_hi = validate.value_range(intent.value, lo, hi, "Range")
        self.inspection.render_filters(self.state)  # the typed boxes show the thumbs' values
        self._refilter()

    def on_set_label_filter(self, intent: i.SetLabelFilter) -> None:
        self.require(Permission.VIEW, "Filter")
        self.state.filters.labels = validate.choice(intent.value, LABEL_FILTERS, "Show")
        self._refilter()

    def on_set_hide_prefiltered(self, intent: i.SetHidePrefiltered) -> None:
        self.require(Permission.VIEW, "Filter")
        self.state.filters.hide_prefiltered = validate.flag(intent.value, "Hide prefiltered")
        self._refilter()

    def on_set_order(self, intent: i.SetOrder) -> None:
        self.require(Permission.VIEW, "Order")
        self.state.order = validate.choice(intent.value, ORDER_MODES, "Order")

    # ------------------------------------------------------------------ selection

    def on_step(self, intent: i.Step) -> None:
        self.require(Permission.VIEW, "Select")
        target = step_target(self.state, 1 if intent.direction > 0 else -1)
        if target is None:
            self._notify("Nothing to select", nothing_shown_reason(self.state), None, 4.0)
            return
        self._select(target)

    def on_next_unlabeled(self, intent: i.NextUnlabeled) -> None:
        self.require(Permission.VIEW, "Select")
        target = next_unlabeled_target(self.state)
        if target is None:
            shown = int(self.state.mask.sum())
            reason = f"All {shown:,} shown candidates are labeled." if shown else nothing_shown_reason(self.state)
            self._notify("Nothing to select", reason, None, 4.0)
            return
        self._select(target)

    def on_select_index(self, intent: i.SelectIndex) -> None:
        self.require(Permission.VIEW, "Select")
        if self.state.grasps is not None:
            self._select(validate.index(intent.index, len(self.state.grasps), "Select"))

    def on_jump_to_key(self, intent: i.JumpToKey) -> None:
        self.require(Permission.VIEW, "Jump to key")
        key = validate.key_text(intent.key, "Key")
        if self.state.grasps is None:
            raise ValueError("no candidates to select from")
        self._select(self.state.grasps.index_of(key))

    def _select(self, index: int, share: bool = True) -> None:
        """Select a candidate: draw it as the hand and fill the inspector (its plots follow
        once the queue is idle, so a burst of keys never waits for plots it leaves behind)."""
        state = self.state
        grasps, name = state.grasps, state.grasps_scene
        if grasps is None or name is None or not 0 <= index < len(grasps):
            return
        key = str(grasps.keys[index])
        view = self.services.inspect(name, grasps, index, state.ranker)
        state.selected = index
        self.candidates.show_selected(grasps, index, view.explanation.spheres_drawn(), visible=not self.sim.replaying)
        self.inspection.render_key(key)
        self.inspector.show(
            grasps, index, int(state.labels[index]), state.sources.get(key), view.explanation,
            self.services.label_sources(name, key), view.breakdown, view.pair_image,
        )
        self._show_adjustment(key)
        self.centre_point.show(centre_point_parts(grasps, index))
        if grasps.planner == "cnn":
            self._show_rectangles()
        self.client.flush()
        self._save_resume()
        if share:
            self._share_view()
        self.services.prefetch(name, grasps, [str(grasps.keys[k]) for k in likely_next(state)])
        if self._plot_key is None:
            self._later(self._send_plots)
        self._plot_key = key

    def _send_plots(self) -> None:
        """Send the plots of the last selection once the queue is idle (and they are not shown yet).

        Only one such callback is ever queued: it goes back behind whatever is waiting, so
        each turn lets the waiting items through. (One callback per selection livelocked:
        after a burst that selected the same candidate twice, two copies each saw the other
        in the queue and put themselves back, forever, on a full core.)
        """
        if not self._queue.empty():  # more items are waiting: plot once they are done
            self._later(self._send_plots)
            return
        key, self._plot_key = self._plot_key, None
        state = self.state
        if key is None or selected_key(state) != key or self.inspector.plotted_key == key or state.grasps_scene is None:
            return
        self.inspector.show_plots(key, self.services.figures(state.grasps_scene, state.grasps, key))
        self.client.flush()

    # ------------------------------------------------------------------ labeling

    def _selected_target(self) -> tuple[str, str, GraspSet] | None:
        state = self.state
        key = selected_key(state)
        if key is None or state.grasps_scene is None or state.grasps is None or not state.mask.any():
            self._notify("Nothing selected", nothing_shown_reason(state), None, 4.0)
            return None
        return state.grasps_scene, key, state.grasps

    def on_label(self, intent: i.Label) -> None:
        self.require(Permission.LABEL, "Label")
        target = self._selected_target()
        if target is None:
            return
        scene, key, grasps = target
        value = validate.integer(intent.value, 0, 2, "Label")
        store_name = self.services.ensure_registered(scene, grasps)
        self.services.store.label(store_name, key, value, self.state.labeler, "human", session=self.session_id)  # type: ignore[arg-type]
        logger.info("label: %s %s = %d by %s", store_name, key, value, self.state.labeler)
        self.services.live.note_labels()
        self._after_write(store_name, (key,), advance=self.state.advance != "stay")

    def on_clear_label(self, intent: i.ClearLabel) -> None:
        self.require(Permission.LABEL, "Clear")
        target = self._selected_target()
        if target is None:
            return
        scene, key, grasps = target
        store_name = self.services.ensure_registered(scene, grasps)
        self.services.store.clear(store_name, key, self.state.labeler, "human", session=self.session_id)  # type: ignore[arg-type]
        logger.info("label: %s %s cleared by %s", store_name, key, self.state.labeler)
        self._after_write(store_name, (key,), advance=False)

    def on_undo(self, intent: i.Undo) -> None:
        self.require(Permission.LABEL, "Undo")
        self._undo_redo(self.services.store.undo, "Undo")

    def on_redo(self, intent: i.Redo) -> None:
        self.require(Permission.LABEL, "Redo")
        self._undo_redo(self.services.store.redo, "Redo")

    def _undo_redo(self, operation, name: str) -> None:
        scene = self.state.grasps_scene
        if scene is None:
            return
        store_name = self.services.store_name(scene)
        event = None
        if self.services.store.scene(store_name) is not None:
            event = operation(self.state.labeler, store_name, session=self.session_id)
        if event is None:
            self._notify(name, f"Nothing to {name.lower()}.", None, 3.0)
            return
        logger.info("label: %s %s %s by %s", store_name, event.key, name.lower(), self.state.labeler)
        self.hub.publish(LabelsChanged(self.client_id, store_name))
        self._labels_changed(store_name, (event.key,))
        index = index_of_key(self.state, event.key)  # select the candidate it changed
        if index is not None:
            self._select(index)
        else:
            self._reselect()

    def _after_write(self, store_name: str, keys: tuple[str, ...], advance: bool) -> None:
        self.hub.publish(LabelsChanged(self.client_id, store_name))
        self._labels_changed(store_name, keys)
        if advance:
            if self.state.advance == "suggested":
                target = suggested_target(self.state, self.services.live_scores(self.state.grasps))
            else:
                target = next_unlabeled_target(self.state)
            if target is not None:
                self._select(target)
                return
        self._reselect()

    def _labels_changed(self, store_name: str, keys: tuple[str, ...] | None = None) -> None:
        """Labels of the scene the store knows as ``store_name`` changed: re-read those of
        ``keys`` (all of them when None), update what depends on them."""
        state = self.state
        if state.grasps is None or state.grasps_scene is None:
            return
        if self.services.store_name(state.grasps_scene) != store_name:
            return
        if keys is None:
            state.labels, state.sources = labels_of(state.grasps, self.services.label_records(state.grasps_scene))
        else:
            for key in keys:
                index = index_of_key(state, key)
                if index is None:
                    continue
                record = self.services.label_record(state.grasps_scene, key)
                state.labels[index] = -1 if record is None else record[0]
                if record is None:
                    state.sources.pop(key, None)
                else:
                    state.sources[key] = record[1]
        if state.color_by == "label":
            self._recolor()
        if state.filters.labels != "all":
            self._refilter()
        else:
            self._redraw()  # a labeled candidate is always drawn
            self._render_count()
            self._render_progress()

    def on_prelabel(self, intent: i.Prelabel) -> None:
        self.require(Permission.LABEL, "Pre-label")
        state = self.state
        if state.grasps is None or state.grasps_scene is None:
            return
        store_name = self.services.ensure_registered(state.grasps_scene, state.grasps)
        written = self.services.store.auto_label_prefiltered(
            store_name, state.grasps.keys, state.grasps.prefilter, session=self.session_id
        )
        self._notify("Pre-labeled", f"{written} prefiltered candidates marked 0 (auto).", "blue", 5.0)
        self.hub.publish(LabelsChanged(self.client_id, store_name))
        self._labels_changed(store_name)

    def on_set_advance(self, intent: i.SetAdvance) -> None:
        self.require(Permission.VIEW, "After a label")
        self.state.advance = validate.choice(intent.value, ADVANCE_MODES, "After a label")

    def on_train(self, intent: i.Train) -> None:
        self.require(Permission.TRAIN, "Train")
        choice = validate.choice(intent.save, TRAIN_SAVE_OPTIONS, "Save")
        save = None if choice == TRAIN_SAVE_BEST else choice
        lock = self.services.train_lock
        if not lock.acquire(blocking=False):
            self._notify("Training busy", "A training run is already in progress.", "yellow", 5.0)
            return
        self.labeling.gui.gui_train.disabled = True
        self.labeling.train_progress(5.0)

        def work() -> None:
            try:
                report = self.services.train(lambda f: self.labeling.train_progress(100.0 * f), save=save)
            except Exception as exc:
                failure = exc
                self._later(lambda: self._train_finished(None, failure))
                return
            finally:
                lock.release()
            self._later(lambda: self._train_finished(report, None))

        threading.Thread(target=work, name="grasplab-train", daemon=True).start()

    def _train_finished(self, report, failure: Exception | None) -> None:
        self.labeling.train_progress(None)
        self._render_labeling()
        if failure is not None:
            raise failure
        self.labeling.show_report(report)
        logger.info("train: saved %s as %s by %s", report.selected, report.model_name, self.state.labeler)
        self.hub.publish(ModelsChanged(self.client_id, tuple(self.services.ranker_names())))
        self.state.ranker = report.model_name
        self._render_planner()
        self._rescore()
        self._notify("Trained", f"Saved {report.model_name}; candidates rescored.", "green", 6.0)

    # ------------------------------------------------------------------ who is labeling

    def on_ask_labeler(self, intent: i.AskLabeler) -> None:
        self.require(Permission.VIEW, "Switch labeler")
        self.labeling.ask_labeler(self.state.labeler, self.gate.required)

    def on_sign_in(self, intent: i.SignIn) -> None:
        self.require(Permission.VIEW, "Sign in")
        name = check_labeler_name(intent.name)
        self.labeling.close_modal()
        if name == self.state.labeler:
            return
        self.state.labeler = name
        if self.gate.per_labeler:
            self.state.unlocked = False  # each name needs its own token
        self.labeling.remember(name)
        self._render_labeling()
        if isinstance(intent.token, str) and intent.token.strip() and not self.state.unlocked:
            self._unlock(intent.token)  # the dialog's token box; a wrong token leaves it read-only
            return
        self._resume(name)

    def on_submit_token(self, intent: i.SubmitToken) -> None:
        self.require(Permission.VIEW, "Unlock")
        self._unlock(intent.token)

    def _unlock(self, token: object) -> None:
        if self.gate.per_labeler and self.state.labeler is None:
            raise ValueError("Token: sign in with your name first")
        if not self.gate.check(token, self.state.labeler):
            self.state.unlocked = False
            self._render_labeling()
            raise ValueError("Wrong token: you can still look, but not label. Check the token and enter it again.")
        self.state.unlocked = True
        self._render_labeling()
        self._notify("Unlocked", "You can label now.", "green", 4.0)
        if self.state.labeler is not None:
            self._resume(self.state.labeler)

    def _resume(self, labeler: str) -> None:
        """Put the labeler back on their last scene, filters and selection (only for writers)."""
        if not self._may(Permission.LABEL):
            return
        saved = self.services.store.load_resume(labeler)
        if saved is None:
            self._save_resume()
            return
        scene = self.services.catalog.from_store_name(saved.scene)
        if scene is None:
            return  # the scene is no longer offered
        filters = FilterState.from_dict(saved.filter_state)
        state = self.state
        replan = self._restore_view(saved.filter_state.get(VIEW_KEY))
        if scene != state.scene_name or state.grasps is None or replan:
            state.pending_key, state.pending_filters = saved.selected_key, filters
            if scene != state.scene_name:
                self._open(scene)
            elif replan:
                self._plan()
            return
        if state.pending_color_by is not None:
            state.color_by, state.pending_color_by = state.pending_color_by, None
            self._recolor()
        self._set_filters(filters)
        self.inspection.render_options(state, feature_bounds(state.grasps, state.filters.range_feature))
        self.inspection.render_filters(state)
        self._refilter()
        index = index_of_key(state, saved.selected_key)
        if index is not None:
            self._select(index)

    def _restore_view(self, saved: object) -> bool:
        """Take the planner and view settings of a resume record (each checked against the
        offer; a stale one is skipped). Returns whether the candidates must be planned again."""
        if not isinstance(saved, dict):
            return False
        state, bounds = self.state, self.services.bounds
        replan = False
        try:
            sample_size = validate.integer(saved.get("sample_size"), bounds.min_sample_size, bounds.max_sample_size, "Sample size")
            seed = validate.integer(saved.get("seed"), 0, bounds.max_seed, "Seed")
            if (sample_size, seed) != (state.sample_size, state.seed):
                state.sample_size, state.seed, replan = sample_size, seed, True
        except validate.Rejected:
            pass
        ranker = saved.get("ranker")
        if isinstance(ranker, str) and ranker in self.services.ranker_names() and ranker != state.ranker:
            state.ranker, replan = ranker, True
        density = saved.get("density")
        if isinstance(density, str) and density in DENSITY_OPTIONS:
            state.density = density
        color_by = saved.get("color_by")
        if isinstance(color_by, str) and color_by != state.color_by:
            state.pending_color_by = color_by  # checked against the options once the candidates are in
        self._render_planner()
        return replan

    def _save_resume(self) -> None:
        """Note that where the labeler left off changed; it is written when the queue is idle."""
        self._resume_dirty = True

    def _idle_resume(self) -> None:
        """Write the resume now if the last write is old enough, else a little later."""
        wait = self._resume_saved_at + RESUME_SAVE_S - time.monotonic()
        if wait <= 0:
            self._write_resume()
        elif self._resume_timer is None:
            def due() -> None:
                self._resume_timer = None
                self._later(self._write_resume)

            self._resume_timer = threading.Timer(wait, due)
            self._resume_timer.daemon = True
            self._resume_timer.start()

    def _write_resume(self) -> None:
        """Remember this labeler's scene, selection, filters and view settings (writers only; a write)."""
        if not self._resume_dirty:
            return
        state = self.state
        if state.labeler is None or state.grasps is None or state.grasps_scene is None or not self._may(Permission.LABEL):
            self._resume_dirty = False
            return
        if state.pending_key is not None or state.pending_filters is not None:
            return  # a resume or follow is still under way
        self._resume_dirty = False
        self._resume_saved_at = time.monotonic()
        store_name = self.services.ensure_registered(state.grasps_scene, state.grasps)
        record = {**state.filters.to_dict(), VIEW_KEY: resume_view(state)}
        self.services.store.save_resume(state.labeler, store_name, selected_key(state), record)

    # ------------------------------------------------------------------ sharing

    def on_set_present(self, intent: i.SetPresent) -> None:
        value = validate.flag(intent.value, "Present to others")
        self.require(Permission.PRESENT if value else Permission.VIEW, "Present")
        if value:
            if self.hub.presenter not in (None, self.client_id):
                self._notify("Presenting", "You took over presenting: followers now see your view.", "blue", 5.0)
            self.hub.set_presenter(self.client_id, self.client_id)
            self._share_view()
        elif self.hub.presenter == self.client_id:
            self.hub.set_presenter(self.client_id, None)

    def on_set_follow(self, intent: i.SetFollow) -> None:
        self.require(Permission.VIEW, "Follow")
        self.state.follow = validate.flag(intent.value, "Follow presenter")
        self._render_sharing()
        view = self.hub.presenter_view
        if self._following() and view is not None:
            self._follow(view.scene, view.key)

    def _following(self) -> bool:
        return self.state.follow and self.hub.presenter not in (None, self.client_id)

    def _share_view(self) -> None:
        if self.hub.presenter == self.client_id:
            self.hub.publish(ViewShared(self.client_id, self.state.scene_name, selected_key(self.state)))

    def _follow(self, scene: str | None, key: str | None) -> None:
        """Take the presenter's scene and selection."""
        if scene is None:
            return
        if scene != self.state.scene_name:
            self.state.pending_key, self.state.pending_filters = key, None
            self._open(scene)
            return
        if self.state.grasps is None:
            self.state.pending_key = key
            return
        index = index_of_key(self.state, key)
        if index is not None and index != self.state.selected:
            self._select(index, share=False)

    def _on_event(self, event: Event) -> None:
        if isinstance(event, LabelsChanged):
            self._labels_changed(event.scene)
        elif isinstance(event, ModelsChanged):
            self._render_planner()
        elif isinstance(event, PresenterChanged):
            if self._presenting and event.presenter not in (None, self.client_id):
                self._notify(
                    "No longer presenting", "Another labeler took over presenting; you now follow them "
                    "(untick Follow presenter in Sharing to keep your own view).", "yellow", 8.0,
                )
            self._presenting = event.presenter == self.client_id
            self._render_sharing()
            view = self.hub.presenter_view
            if self._following() and view is not None:
                self._follow(view.scene, view.key)
        elif isinstance(event, ViewShared):
            if self._following():
                self._follow(event.scene, event.key)
        elif isinstance(event, ReplayShared):
            if self._following():
                self._show_replay(event.outcome, event.key, event.mode, play=False)

    # ------------------------------------------------------------------ adjustment (seed 004)

    @property
    def _units(self) -> dict[str, str]:
        return {**self.services.units, **TERM_UNITS}

    def on_set_adjust(self, intent: i.SetAdjust) -> None:
        self.require(Permission.VIEW, "Adjust")
        self.state.adjust = validate.choice(intent.value, ADJUST_MODES, "Adjust")
        self._adjust()

    def on_set_adjust_view(self, intent: i.SetAdjustView) -> None:
        self.require(Permission.SIM if intent.value == VIEW_HAND else Permission.VIEW, "Adjust on the hand camera")
        self.state.adjust_view = validate.choice(intent.value, ADJUST_VIEWS, "Adjust on")
        self._adjust()

    def _adjust(self) -> None:
        """Adjust the shown candidates' best in a job thread (the hand camera in a sim worker); the newest wins."""
        state = self.state
        self._adjust_generation += 1
        generation = self._adjust_generation
        if state.adjusted is not None:
            state.adjusted = None
            if state.color_by in TERM_UNITS:  # an adjust_* colour goes with its run
                state.color_by = "score"
            if state.grasps is not None:
                self.inspection.render_options(state, feature_bounds(state.grasps, state.filters.range_feature))
            self._recolor()
        if state.adjust == "off" or state.grasps is None or state.grasps_scene is None:
            self.adjust.status("")
            self.adjust.clear()
            return
        if state.adjust_view == VIEW_HAND and not self._may(Permission.SIM):
            # The hand camera runs in a sim worker: a client that has since become read-only
            # (a wrong token, another labeler's name) falls back to the scene cloud.
            state.adjust_view = VIEW_SCENE
            self._notify("Adjust on", "The hand camera needs labeling access; adjusting on the scene cloud.", None)
            self._render_controls()
        name, grasps, search, view = state.grasps_scene, state.grasps, state.adjust, state.adjust_view
        chosen = best_keys(grasps)
        keys = [str(grasps.keys[k]) for k in chosen]
        poses, widths = grasps.T_world_grasp[chosen].copy(), grasps.width[chosen].copy()
        self.adjust.status(f"adjusting {len(keys)} candidates ({search}, {view}) …")

        def work() -> None:
            try:
                scene = self.services.catalog.load(name)
                if view == VIEW_HAND:
                    path = self.services.catalog.path(name)
                    found = self.services.run_in_worker(adjust_keys, scene, keys, poses, widths, search, view,
                                                        path if path.is_dir() else None)
                else:
                    found = adjust_keys(scene, keys, poses, widths, search, view)
            except Exception as exc:
                failure = exc
                self._later(lambda: self._adjust_failed(generation, failure))
                return
            self._later(lambda: self._adjust_done(generation, AdjustedRun(name, search, view, *found)))  # type: ignore[misc]

        threading.Thread(target=work, name="grasplab-adjust", daemon=True).start()

    def _adjust_failed(self, generation: int, exc: Exception) -> None:
        if generation == self._adjust_generation:
            self.adjust.status("")
            raise exc

    def _adjust_done(self, generation: int, run: AdjustedRun) -> None:
        state = self.state
        if generation != self._adjust_generation or not run.matches(state.grasps_scene, state.adjust, state.adjust_view):
            return
        state.adjusted = run
        statuses = [result.status for result in run.results.values()]
        self.adjust.status(f"{statuses.count('adjusted')} of {len(statuses)} best candidates adjusted "
                           f"({run.search}, {run.view}); colour by adjust_* to compare them")
        self.inspection.render_options(state, feature_bounds(state.grasps, state.filters.range_feature))
        self._recolor()
        self._show_adjustment(selected_key(state))

    def _show_adjustment(self, key: str | None) -> None:
        """Draw the selected candidate's adjustment, or say why there is none."""
        run = self.state.adjusted
        if run is None or key is None:
            self.adjust.clear()
            return
        result = run.results.get(key)
        if result is None:
            self.adjust.clear(f"`{key}` is not among the {len(run.results)} best candidates that were adjusted.")
            return
        self.adjust.show(result, run.clouds.get(key), run.search, run.view)

    # ------------------------------------------------------------------ simulation

    def on_run_sim(self, intent: i.RunSim) -> None:
        self.require(Permission.SIM, "Run in sim")
        state = self.state
        key, scene, grasps, index = selected_key(state), state.grasps_scene, state.grasps, state.selected
        if key is None or scene is None or grasps is None or index is None:
            self._notify("Nothing selected", nothing_shown_reason(state), None, 4.0)
            return
        if self._simulating:
            self._notify("Simulation busy", "A simulation run is already in progress.", "yellow", 5.0)
            return
        self._simulating = True
        mode, play = state.sim_mode, bool(intent.play)
        self.sim.running(key, mode)
        T_world_grasp, width = grasps.T_world_grasp[index].copy(), float(grasps.width[index])
        kind = str(candidate_kinds(grasps)[index])  # GPA sets mix suction, three and two fingers

        def work() -> None:
            try:
                outcome = self.services.simulate(scene, T_world_grasp, width, mode, kind)
            except Exception as exc:
                failure = exc
                self._later(lambda: self._sim_finished(scene, key, mode, None, failure))
                return
            self._later(lambda: self._sim_finished(scene, key, mode, outcome, None, play))

        threading.Thread(target=work, name="grasplab-sim", daemon=True).start()

    def _sim_finished(
        self, scene: str, key: str, mode: str, outcome, failure: Exception | None, play: bool = False
    ) -> None:
        self._simulating = False
        self.sim.running(None, None)
        if failure is not None:
            self.sim.banner("")
            raise failure
        logger.info("sim: %s %s (%s mode): %s", scene, key, mode, outcome.sentence())
        self._show_replay(outcome, key, mode, play)
        state = self.state
        if state.store_sim and self._may(Permission.LABEL) and state.grasps is not None and scene == state.grasps_scene:
            from sim.simlabel import label_from_fraction

            store_name = self.services.ensure_registered(scene, state.grasps)
            value = label_from_fraction(1.0 if outcome.success else 0.0)
            self.services.store.label(store_name, key, value, state.labeler or "sim", "sim", session=self.session_id)
            self.hub.publish(LabelsChanged(self.client_id, store_name))
            self._labels_changed(store_name, (key,))
        self.hub.publish(ReplayShared(self.client_id, outcome, key, mode))

    def _show_replay(self, outcome, key: str | None, mode: str, play: bool) -> None:
        """The outcome's banner and replay: the selected hand hidden, the camera on the grasp."""
        if not self.sim.show_outcome(outcome, key, mode, play=play):
            return
        self.candidates.set_selected_visible(False)
        trace = outcome.trace
        if self.state.scene is not None and trace is not None:
            target = trace.T_world_grasp[:3, 3] + np.array([0.0, 0.0, REPLAY_LIFT_CENTRE])
            self.scene_panel.frame_point(self.state.scene, target, REPLAY_RADIUS)

    def on_set_sim_mode(self, intent: i.SetSimMode) -> None:
        self.require(Permission.VIEW, "Mode")
        self.state.sim_mode = validate.choice(intent.value, SIM_MODES, "Mode")

    def on_set_store_sim(self, intent: i.SetStoreSim) -> None:
        self.require(Permission.VIEW, "Store as sim label")
        self.state.store_sim = validate.flag(intent.value, "Store as sim label")

    def on_play_pause(self, intent: i.PlayPause) -> None:
        self.require(Permission.VIEW, "Replay")
        self.sim.play_pause()

    def on_scrub_replay(self, intent: i.ScrubReplay) -> None:
        self.require(Permission.VIEW, "Replay")
        last = max(0, self.sim.player.n_frames - 1)
        self.sim.scrub(validate.integer(intent.frame, 0, last, "Frame"))

    def on_set_speed(self, intent: i.SetSpeed) -> None:
        self.require(Permission.VIEW, "Speed")
        self.state.speed = validate.choice(intent.value, SPEEDS, "Speed")
        self.sim.render(self.state)

    def on_clear_replay(self, intent: i.ClearReplay) -> None:
        self.require(Permission.VIEW, "Replay")
        self.sim.clear()
        self.candidates.set_selected_visible(self.state.selected is not None)
