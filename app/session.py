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
import uuid
from collections.abc import Callable

import numpy as np
import viser

from app import intents as i
from app import validate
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
from app.panels.candidates import CandidatesLayer
from app.panels.inspection import InspectionPanel
from app.panels.inspector import InspectorPanel
from app.panels.labeling import LabelingPanel
from app.panels.scene import ScenePanel
from app.panels.sim import SimPanel
from app.permissions import Permission, Refused, TokenGate, check_labeler_name, refusal
from app.records import TRAIN_SAVE_BEST, TRAIN_SAVE_OPTIONS
from app.services import Services
from app.state import (
    ADVANCE_MODES,
    FILL_MODES,
    MAX_TOP_N,
    NO_RANGE,
    ORDER_MODES,
    SIM_MODES,
    SPEEDS,
    ClientState,
    DepthView,
    color_options,
    compute_mask,
    counts_line,
    feature_bounds,
    index_of_key,
    labels_of,
    next_unlabeled_target,
    progress_percent,
    range_options,
    selected_key,
    step_target,
)
from app.view_model import LABEL_FILTERS, FilterState, candidate_colors
from core.errors import GraspLabError
from core.grasps import GraspSet

logger = logging.getLogger("grasplab.app")
MAX_PENDING = 256  # intents queued per client; beyond this a flood is dropped
USER_ERRORS = (GraspLabError, ValueError, FileNotFoundError, PermissionError, TimeoutError)
NOTICE_SECONDS = 6.0
ERROR_SECONDS = 12.0
TITLES = {  # notification title of a failed intent
    i.OpenScene: "Could not open the scene",
    i.Replan: "Planner failed",
    i.SetRanker: "Could not rank",
    i.SetColorBy: "Could not colour",
    i.JumpToKey: "Could not jump",
    i.Label: "Could not label",
    i.ClearLabel: "Could not clear",
    i.Undo: "Could not undo",
    i.Redo: "Could not redo",
    i.Prelabel: "Could not pre-label",
    i.Train: "Training failed",
    i.SignIn: "Could not set the labeler",
    i.SubmitToken: "Could not unlock",
    i.SetPresent: "Could not present",
    i.RunSim: "Simulation failed",
}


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
        self._queue: queue.SimpleQueue[object] = queue.SimpleQueue()
        self._pending = 0  # client intents queued and not yet applied
        self._pending_lock = threading.Lock()
        self._closed = False
        self._planning = False
        self._simulating = False
        self.labeling = LabelingPanel(client, self.dispatch, token_box=gate.required)
        self.scene_panel = ScenePanel(client, self.dispatch, services.catalog.names(), services.default_scene)
        self.inspection = InspectionPanel(client, self.dispatch, self.state, services.bounds, services.ranker_names())
        self.candidates = CandidatesLayer(client, self.dispatch)
        self.inspector = InspectorPanel(client)
        self.sim = SimPanel(client, self.dispatch)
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
        """The client has gone: stop the worker and drop references."""
        self._closed = True
        self._queue.put(None)
        self.sim.close()
        with self._lock:
            self.candidates.close()
            self.labeling.close()
            self.state = ClientState()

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
                self._apply(item)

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
        self.inspection.render_planner(state, self.services.ranker_names())
        if state.grasps is not None:
            self.inspection.render_options(state, feature_bounds(state.grasps, state.filters.range_feature))
        self.inspection.render_filters(state)
        self.inspection.render_key(selected_key(state))
        self._render_labeling()
        self.sim.render(state)

    def _render_labeling(self) -> None:
        self.labeling.render(self.state, self._may(Permission.LABEL), self._may(Permission.TRAIN))
        self._render_sharing()

    def _render_sharing(self) -> None:
        presenter = self.hub.presenter
        self.labeling.render_sharing(presenter == self.client_id, presenter is not None, self.state.follow)

    def _render_progress(self) -> None:
        if self.state.grasps is not None:
            self.labeling.render_progress(progress_percent(self.state), counts_line(self.state))

    def _recolor(self) -> None:
        state = self.state
        if state.grasps is None:
            return
        colors, legend = candidate_colors(state.grasps, state.labels, state.color_by, self.services.units)
        self.candidates.set_colors(colors)
        self.client.flush()
        self.inspection.render_legend(legend)

    def _refilter(self) -> None:
        state = self.state
        if state.grasps is None:
            return
        state.mask = compute_mask(state)
        self.candidates.set_mask(state.grasps, state.mask)
        self.client.flush()
        self.inspection.render_count(state)
        self._render_progress()
        self._save_resume()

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
        self.candidates.clear_selected()
        self.inspector.clear()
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
        self.scene_panel.show_scene(scene, depth, self.config.style, frame_camera)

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

    # ------------------------------------------------------------------ planning and ranking

    def on_set_sample_size(self, intent: i.SetSampleSize) -> None:
        self.require(Permission.VIEW, "Sample size")
        bounds = self.services.bounds
        self.state.sample_size = validate.integer(intent.value, bounds.min_sample_size, bounds.max_sample_size, "Sample size")

    def on_set_seed(self, intent: i.SetSeed) -> None:
        self.require(Permission.VIEW, "Seed")
        self.state.seed = validate.integer(intent.value, 0, self.services.bounds.max_seed, "Seed")

    def on_replan(self, intent: i.Replan) -> None:
        defaults = self.services.planner_defaults
        at_defaults = (self.state.sample_size, self.state.seed) == (defaults.sample_size, defaults.seed)
        self.require(Permission.VIEW if at_defaults else Permission.PLAN, "Re-plan")
        if self._planning:
            self._notify("Planner busy", "A planner run is already in progress.", "yellow", 5.0)
            return
        self.state.pending_key = selected_key(self.state) if self.state.pending_key is None else self.state.pending_key
        self._plan()

    def _plan(self) -> None:
        """Plan the state's scene in a job thread; the newest request wins."""
        state = self.state
        if state.scene_name is None:
            return
        state.plan_generation += 1
        generation, name = state.plan_generation, state.scene_name
        sample_size, seed, ranker = state.sample_size, state.seed, state.ranker
        self._planning = True
        self.inspection.progress(0.0)

        def report(fraction: float, _message: str = "") -> None:
            if generation == self.state.plan_generation:
                self.inspection.progress(100.0 * fraction)

        def work() -> None:
            try:
                grasps = self.services.rank(self.services.plan(name, sample_size, seed, progress=report), ranker)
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
        self._show_grasps(grasps, key)

    def _show_grasps(self, grasps: GraspSet, key: str | None) -> None:
        """Draw a (re)ranked run: rebuild the glyph node once, colour and filter it, select ``key``."""
        state = self.state
        state.grasps, state.grasps_scene, state.selected = grasps, state.scene_name, None
        state.labels, state.sources = labels_of(grasps, self.services.label_records(state.scene_name))
        if state.color_by not in color_options(state):
            state.color_by = "score"
        if state.pending_filters is not None:
            self._set_filters(state.pending_filters)
            state.pending_filters = None
        elif state.filters.range_feature is not None and state.filters.range_feature not in grasps.feature_names:
            state.filters = FilterState(state.filters.top_n, None, labels=state.filters.labels,
                                        hide_prefiltered=state.filters.hide_prefiltered)
        state.mask = compute_mask(state)
        colors, legend = candidate_colors(grasps, state.labels, state.color_by, self.services.units)
        self.candidates.show(grasps, colors, state.mask)
        self.inspection.render_options(state, feature_bounds(grasps, state.filters.range_feature))
        self.inspection.render_filters(state)
        self.inspection.render_legend(legend)
        self.inspection.render_count(state)
        self.inspection.render_key(None)
        self.inspector.clear()
        self._render_progress()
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
        self.state.filters.top_n = validate.integer(intent.value, 0, MAX_TOP_N, "Top N")
        self._refilter()

    def on_set_range_feature(self, intent: i.SetRangeFeature) -> None:
        self.require(Permission.VIEW, "Filter")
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
        filters = self.state.filters
        if filters.range_feature is None:
            raise validate.Rejected("Range: choose a feature in Range on first")
        lo, hi = feature_bounds(self.state.grasps, filters.range_feature)
        filters.range_lo, filters.range_hi = validate.value_range(intent.value, lo, hi, "Range")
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
        if target is not None:
            self._select(target)

    def on_next_unlabeled(self, intent: i.NextUnlabeled) -> None:
        self.require(Permission.VIEW, "Select")
        target = next_unlabeled_target(self.state)
        if target is not None:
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
        """Select a candidate: draw it full size and fill the inspector."""
        state = self.state
        grasps, name = state.grasps, state.grasps_scene
        if grasps is None or name is None or not 0 <= index < len(grasps):
            return
        key = str(grasps.keys[index])
        explanation = self.services.explain(name, grasps, key)
        state.selected = index
        self.candidates.show_selected(grasps, index, self.services.gripper, explanation.spheres_drawn())
        self.inspection.render_key(key)
        self.inspector.show(
            grasps, index, int(state.labels[index]), state.sources.get(key), explanation,
            self.services.label_sources(name, key),
        )
        self.client.flush()
        self._save_resume()
        if share:
            self._share_view()

    def _reselect(self) -> None:
        if self.state.selected is not None:
            self._select(self.state.selected, share=False)

    # ------------------------------------------------------------------ labeling

    def _selected_target(self) -> tuple[str, str, GraspSet] | None:
        state = self.state
        key = selected_key(state)
        if key is None or state.grasps_scene is None or state.grasps is None:
            self._notify("Nothing selected", "Select a candidate first.", None, 4.0)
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
        self._after_write(store_name, advance=self.state.advance == "next unlabeled")

    def on_clear_label(self, intent: i.ClearLabel) -> None:
        self.require(Permission.LABEL, "Clear")
        target = self._selected_target()
        if target is None:
            return
        scene, key, grasps = target
        store_name = self.services.ensure_registered(scene, grasps)
        self.services.store.clear(store_name, key, self.state.labeler, "human", session=self.session_id)  # type: ignore[arg-type]
        self._after_write(store_name, advance=False)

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
        self._after_write(store_name, advance=False)
        index = index_of_key(self.state, event.key)
        if index is not None:
            self._select(index)

    def _after_write(self, store_name: str, advance: bool) -> None:
        self.hub.publish(LabelsChanged(self.client_id, store_name))
        self._labels_changed(store_name)
        if advance:
            target = next_unlabeled_target(self.state)
            if target is not None:
                self._select(target)
        else:
            self._reselect()

    def _labels_changed(self, store_name: str) -> None:
        """Labels of the scene the store knows as ``store_name`` changed: re-read them."""
        state = self.state
        if state.grasps is None or state.grasps_scene is None:
            return
        if self.services.store_name(state.grasps_scene) != store_name:
            return
        state.labels, state.sources = labels_of(state.grasps, self.services.label_records(state.grasps_scene))
        if state.color_by == "label":
            self._recolor()
        if state.filters.labels != "all":
            self._refilter()
        else:
            self.inspection.render_count(state)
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
        self.hub.publish(ModelsChanged(self.client_id, tuple(self.services.ranker_names())))
        self.state.ranker = report.model_name
        self.inspection.render_planner(self.state, self.services.ranker_names())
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
        self._resume(name)

    def on_submit_token(self, intent: i.SubmitToken) -> None:
        self.require(Permission.VIEW, "Unlock")
        if self.gate.per_labeler and self.state.labeler is None:
            raise ValueError("Token: sign in with your name first")
        if not self.gate.check(intent.token, self.state.labeler):
            self.state.unlocked = False
            self._render_labeling()
            raise ValueError("Token: wrong token")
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
        if scene != state.scene_name or state.grasps is None:
            state.pending_key, state.pending_filters = saved.selected_key, filters
            if scene != state.scene_name:
                self._open(scene)
            return
        self._set_filters(filters)
        self.inspection.render_options(state, feature_bounds(state.grasps, state.filters.range_feature))
        self.inspection.render_filters(state)
        self._refilter()
        index = index_of_key(state, saved.selected_key)
        if index is not None:
            self._select(index)

    def _save_resume(self) -> None:
        """Remember this labeler's scene, selection and filters (writers only; a write)."""
        state = self.state
        if state.labeler is None or state.grasps is None or state.grasps_scene is None or not self._may(Permission.LABEL):
            return
        if state.pending_key is not None or state.pending_filters is not None:
            return  # a resume or follow is still under way
        store_name = self.services.ensure_registered(state.grasps_scene, state.grasps)
        self.services.store.save_resume(state.labeler, store_name, selected_key(state), state.filters.to_dict())

    # ------------------------------------------------------------------ sharing

    def on_set_present(self, intent: i.SetPresent) -> None:
        value = validate.flag(intent.value, "Present to others")
        self.require(Permission.PRESENT if value else Permission.VIEW, "Present")
        if value:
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
            self.inspection.render_planner(self.state, list(self.services.ranker_names()))
        elif isinstance(event, PresenterChanged):
            self._render_sharing()
            view = self.hub.presenter_view
            if self._following() and view is not None:
                self._follow(view.scene, view.key)
        elif isinstance(event, ViewShared):
            if self._following():
                self._follow(event.scene, event.key)
        elif isinstance(event, ReplayShared):
            if self._following():
                self.sim.show_outcome(event.outcome, event.key, event.mode)

    # ------------------------------------------------------------------ simulation

    def on_run_sim(self, intent: i.RunSim) -> None:
        self.require(Permission.SIM, "Run in sim")
        state = self.state
        key, scene, grasps, index = selected_key(state), state.grasps_scene, state.grasps, state.selected
        if key is None or scene is None or grasps is None or index is None:
            self._notify("Nothing selected", "Select a candidate first.", None, 4.0)
            return
        if self._simulating:
            self._notify("Simulation busy", "A simulation run is already in progress.", "yellow", 5.0)
            return
        self._simulating = True
        mode = state.sim_mode
        self.sim.running(key, mode)
        T_world_grasp, width = grasps.T_world_grasp[index].copy(), float(grasps.width[index])

        def work() -> None:
            try:
                outcome = self.services.simulate(scene, T_world_grasp, width, mode)
            except Exception as exc:
                failure = exc
                self._later(lambda: self._sim_finished(scene, key, mode, None, failure))
                return
            self._later(lambda: self._sim_finished(scene, key, mode, outcome, None))

        threading.Thread(target=work, name="grasplab-sim", daemon=True).start()

    def _sim_finished(self, scene: str, key: str, mode: str, outcome, failure: Exception | None) -> None:
        self._simulating = False
        self.sim.running(None, None)
        if failure is not None:
            self.sim.banner("")
            raise failure
        self.sim.show_outcome(outcome, key, mode)
        state = self.state
        if state.store_sim and self._may(Permission.LABEL) and state.grasps is not None and scene == state.grasps_scene:
            from sim.simlabel import label_from_fraction

            store_name = self.services.ensure_registered(scene, state.grasps)
            value = label_from_fraction(1.0 if outcome.success else 0.0)
            self.services.store.label(store_name, key, value, state.labeler or "sim", "sim", session=self.session_id)
            self.hub.publish(LabelsChanged(self.client_id, store_name))
            self._labels_changed(store_name)
        self.hub.publish(ReplayShared(self.client_id, outcome, key, mode))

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
