"""What every session shares, with no viser: the scene catalogue, planning and ranking with
their caches, models, the label store, training and the simulator.

Sessions call these; nothing here knows a GUI or a client. Results are typed records
(``GraspSet``, ``Explanation``, ``TrainReport``, ``GraspOutcome``).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from app.cache import LRU
from app.config import ServeConfig
from app.contributions import ScoreBreakdown, breakdown_of
from app.live import REFIT_EVERY, LiveRanker
from app.planner_choice import (
    EDGE_PAIRS,
    metric_units,
    picking_order_markdown,
    plan_registered,
    planner_explanation,
    uses_edge_pairs,
)
from app.records import Explanation, TrainReport, TrainRow
from core.grasps import GraspSet
from core.scene import Scene
from core.scene_io import (
    SceneIdentity,
    default_scene_name,
    load_any,
    resolve_scene,
    scene_identity,
    shipped_scene_names,
    static_scenes_dir,
)

if TYPE_CHECKING:
    from core.ranking.selection import TrainReport as SelectionReport

logger = logging.getLogger("grasplab.app")
HEURISTIC = "heuristic"
SCENE_CACHE_SIZE = 8  # scenes (and their feature contexts) kept decoded in memory
MODEL_CACHE_SIZE = 16
MAX_PREFETCH = 6  # explanations queued ahead at most
INSPECT_CACHE_SIZE = 512  # candidates' explanations, pair images and plots kept
LABELED_PLAN_CACHE_SIZE = 8  # plans joined with the scene's labeled keys
SIM_SEED = 0  # the browser's sim runs are deterministic
SIM_WORKERS = 2  # worker processes for "Run in sim"
SIM_TIMEOUT_S = 300.0  # a trial is bounded by step counts; this only guards a hung worker

Progress = Callable[[float, str], None]


class NotInCatalogue(ValueError):
    """A scene name the catalogue does not offer (the text never says whether a path exists)."""


class SceneCatalog:
    """The scenes a client may open: folders under ``scenes_dir``, the shipped ones, and
    the server's start scene. Loaded scenes are cached (LRU), keyed by catalogue name.
    """

    def __init__(self, scenes_dir: Path | None, start_scene: str, cache_size: int = SCENE_CACHE_SIZE) -> None:
        self.scenes_dir = scenes_dir
        self.start_scene = start_scene
        self._cache = LRU(cache_size)
        self._identities = LRU(cache_size)

    def names(self) -> list[str]:
        """Catalogue names: the start scene, folders under scenes_dir, then the shipped scenes."""
        extra = []
        if self.scenes_dir is not None and self.scenes_dir.is_dir():
            extra = sorted(p.parent.name for p in self.scenes_dir.glob("*/scene.json"))
        names = extra + [n for n in shipped_scene_names() if n not in extra]
        if self.start_scene not in names:
            names.insert(0, self.start_scene)
        return names

    def roots(self) -> list[Path]:
        """Where scenes are looked up by name: scenes_dir, then the shipped scenes."""
        return [p for p in (self.scenes_dir, static_scenes_dir()) if p is not None]

    def check(self, name: object) -> str:
        """``name`` if the catalogue offers it; NotInCatalogue otherwise."""
        if not isinstance(name, str) or name not in self.names():
            raise NotInCatalogue("Scene: not a scene of this server's catalogue")
        return name

    def path(self, name: str) -> Path:
        """The folder (or .npz) of a catalogue name."""
        return resolve_scene(self.check(name), self.scenes_dir)

    def load(self, name: str) -> Scene:
        """Load (or fetch from the cache) a catalogue scene."""
        name = self.check(name)
        scene = self._cache.get(name)
        if scene is None:
            scene = load_any(name, self.scenes_dir)
            self._cache.put(name, scene)
        return scene  # type: ignore[return-value]

    def identity(self, name: str) -> SceneIdentity:
        """Who a catalogue scene is in the label store (``core.scene_io.scene_identity``):
        its scene.json name, its content hash and the folder or .npz it comes from."""
        identity = self._identities.get(name)
        if identity is None:
            identity = scene_identity(self.load(name), path=self.path(name))
            self._identities.put(name, identity)
        return identity  # type: ignore[return-value]

    def from_store_name(self, store_name: str) -> str | None:
        """The catalogue name of a scene known to the store by ``store_name``, or None."""
        names = self.names()
        if store_name in names and self.identity(store_name).name == store_name:
            return store_name
        for name in names:
            try:
                if self.identity(name).name == store_name:
                    return name
            except ValueError:  # a broken scene of the catalogue is skipped
                continue
        return None


def grasps_nbytes(grasps: object) -> int:
    """Bytes of a GraspSet's arrays (what a cached plan holds)."""
    arrays = [getattr(grasps, name, None) for name in (
        "keys", "T_world_grasp", "width", "contacts_world", "contacts_px", "features", "quality", "scores", "prefilter",
    )]
    return max(1, sum(int(a.nbytes) for a in arrays if isinstance(a, np.ndarray)))


@dataclass(frozen=True)
class InspectorView:
    """What the inspector shows for one candidate under one ranker (cached per key)."""

    explanation: Explanation
    breakdown: ScoreBreakdown | None
    pair_image: npt.NDArray[np.uint8] | None


class Services:
    """The shared back end of every session (thread-safe)."""

    def __init__(self, config: ServeConfig) -> None:
        from core.planners.edge_pairs import PlannerConfig
        from labeling.store import LabelStore

        self.config = config
        self.planner_defaults = config.planner
        self.bounds = config.bounds
        start = config.scene or default_scene_name()
        self.catalog = SceneCatalog(config.scenes_dir, start)
        self.default_scene = start
        self.catalog.load(start)  # fail fast on a bad --scene, before the port is bound
        self.planner_config = PlannerConfig()
        self.gripper = self.planner_config.gripper
        self.units = {info.name: info.unit for info in self.planner_config.registry()}
        self.units.update(metric_units())  # the GPA planners' metric columns (issue 14)
        self._reports: dict[tuple[str, str], tuple] = {}  # (scene, planner) -> its last plan's object reports
        self._plans = LRU(max_bytes=config.plan_cache_bytes, weigh=grasps_nbytes)
        self._plan_locks: dict[tuple, threading.Lock] = {}
        self._contexts = LRU(SCENE_CACHE_SIZE)
        self._explained = LRU(INSPECT_CACHE_SIZE)
        # Explanations of the candidates a labeler will likely select next, computed while they look.
        self._explain_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="grasplab-prefetch")
        self._explaining: dict[tuple[str, str], Future] = {}
        self._figures = LRU(INSPECT_CACHE_SIZE)
        self._labeled_plans = LRU(LABELED_PLAN_CACHE_SIZE)
        self._models: dict[str, Path] = {}
        self._loaded_models = LRU(MODEL_CACHE_SIZE)
        self._lock = threading.Lock()
        for path in config.models:
            self.register_model(path)
        self.default_ranker = next(iter(self._models), HEURISTIC)
        self.store = LabelStore(config.db)
        self.live = LiveRanker(self._live_arrays, REFIT_EVERY, str(config.db))
        self._offer_trained_model()
        self._registered: set[tuple[str, str]] = set()
        self.train_lock = threading.Lock()
        self._backend = None

    # ------------------------------------------------------------------ models and ranking

    def _offer_trained_model(self) -> None:
        """Offer the model the Train button saved beside the store in an earlier run."""
        from labeling.train import model_path_for

        trained = model_path_for(self.config.db)
        if trained.is_file():
            try:
                self.register_model(trained)
            except ValueError as exc:  # a broken file must not stop the server
                logger.warning("not offering %s: %s", trained, exc)

    def _live_arrays(self) -> dict:
        from labeling.training_set import training_arrays

        return training_arrays(self.store, None, self.planner_config, self.catalog.roots())

    def live_scores(self, grasps: GraspSet | None) -> npt.NDArray[np.float64] | None:
        """(N,) the live ranker's scores of ``grasps`` (columns by name), or None before its
        first fit or when it cannot score these candidates (another planner's features)."""
        from core.ranking import score_grasps
        from core.ranking.errors import ModelFeatureMismatchError

        live = self.live.current
        if live is None or grasps is None:
            return None
        try:
            return score_grasps(live.model, grasps)
        except ModelFeatureMismatchError:
            return None

    def ranker_names(self) -> list[str]:
        """Heuristic, then each registered model by file name."""
        with self._lock:
            return [HEURISTIC, *self._models]

    def register_model(self, path: Path) -> str:
        """Offer a saved ranker model (a JSON file); returns its name."""
        from core.ranking import load_model

        path = Path(path)
        load_model(path)  # validate now: a bad file is refused with a clear error
        with self._lock:
            self._models[path.name] = path
        self._loaded_models.put(path.name, None)
        return path.name

    def rank(self, grasps: GraspSet, ranker: str) -> GraspSet:
        """Score candidates with the heuristic or a registered model."""
        from core.features.heuristic import heuristic_score
        from core.ranking import check_model_features, load_model, score_grasps

        if len(grasps) == 0:
            return grasps
        if not uses_edge_pairs(grasps.planner):  # the heuristic and the models score the 42 features
            return grasps
        if ranker == HEURISTIC:
            return grasps.with_scores(heuristic_score(grasps.features, grasps.feature_names))
        with self._lock:
            path = self._models.get(ranker)
        if path is None:
            raise ValueError(f"Ranker: unknown model {ranker!r}")
        model = self._loaded_models.get(ranker)
        if model is None:
            model = load_model(path)
            self._loaded_models.put(ranker, model)
        check_model_features(model, grasps.feature_names)
        return grasps.with_scores(score_grasps(model, grasps))  # columns by name (issue 11)

    # ------------------------------------------------------------------ planning

    def plan(
        self, name: str, sample_size: int, seed: int, progress: Progress | None = None, planner: str = EDGE_PAIRS
    ) -> GraspSet:
        """The planner's run of a catalogue scene, joined with every labeled candidate of the
        scene the sample missed, so no label is ever hidden by a sample size or seed.

        A pair's features depend only on the scene and its two pixels
        (``core.planners.edge_pairs``), so the labeled pairs are computed directly
        (``features_for_keys``) and appended after the sample.
        """
        grasps = self.sampled_plan(name, sample_size, seed, progress, planner)
        return self._with_labeled(name, grasps) if uses_edge_pairs(planner) else grasps

    def _with_labeled(self, name: str, grasps: GraspSet) -> GraspSet:
        from core.planners.edge_pairs import features_for_keys

        labeled = set(self.label_records(name))
        missing = sorted(labeled - set(grasps.keys.tolist()))
        if not missing:
            return grasps
        cache_key = (name, id(grasps), len(grasps), tuple(missing))
        joined = self._labeled_plans.get(cache_key)
        if joined is not None:
            return joined  # type: ignore[return-value]
        scene, context = self.catalog.load(name), self.feature_context(name)
        try:
            extra = features_for_keys(scene, missing, self.planner_config, context=context)
        except ValueError:  # a stored key this scene cannot make (e.g. a pixel without depth): one by one
            parts = []
            for key in missing:
                try:
                    parts.append(features_for_keys(scene, [key], self.planner_config, context=context))
                except ValueError as exc:
                    logger.warning("scene %r: labeled key %s not shown: %s", name, key, exc)
            if not parts:
                return grasps
            extra = GraspSet.concat(parts)
        if len(grasps) == 0:
            joined = extra
        else:
            joined = GraspSet.concat([grasps, extra.with_scores(extra.quality)])
        logger.info("scene %r: %d labeled candidates outside the sample added to the plan", name, len(extra))
        self._labeled_plans.put(cache_key, joined)
        return joined

    def sampled_plan(
        self, name: str, sample_size: int, seed: int, progress: Progress | None = None, planner: str = EDGE_PAIRS
    ) -> GraspSet:
        """The planner's run of a catalogue scene (cached by bytes, one run per settings at a time).

        ``planner`` is one of ``app.planner_choice.PLANNER_OPTIONS``; the sample size applies to
        the edge-pair planner only.
        """
        from core.planners.edge_pairs import plan

        if not uses_edge_pairs(planner):
            return self._plan_registered(name, planner, seed, progress)
        bounds = self.bounds
        if not bounds.min_sample_size <= sample_size <= bounds.max_sample_size:
            raise ValueError(
                f"Sample size: expected {bounds.min_sample_size:,}..{bounds.max_sample_size:,}, got {sample_size:,}"
            )
        scene = self.catalog.load(name)
        key = (name, int(sample_size), int(seed))
        with self._lock:
            lock = self._plan_locks.setdefault(key, threading.Lock())
        with lock:
            grasps = self._plans.get(key)
            if grasps is None:
                config = dataclasses.replace(
                    self.planner_config,
                    candidates=dataclasses.replace(self.planner_config.candidates, sample_size=int(sample_size)),
                )
                grasps = plan(scene, config, seed=int(seed), progress=progress)
                self._plans.put(key, grasps)
        with self._lock:
            self._plan_locks.pop(key, None)
        self.feature_context(name)  # warm now, so the first click's inspector is quick
        if progress is not None:
            progress(1.0, "done")
        return grasps  # type: ignore[return-value]

    def _plan_registered(self, name: str, planner: str, seed: int, progress: Progress | None) -> GraspSet:
        scene = self.catalog.load(name)
        key = (name, planner, int(seed))
        with self._lock:
            lock = self._plan_locks.setdefault(key, threading.Lock())
        with lock:
            cached = self._plans.get(key)
            if cached is None:
                grasps, reports = plan_registered(scene, planner, int(seed), progress)
                self._plans.put(key, grasps)
                with self._lock:
                    self._reports[(name, planner)] = reports
            else:
                grasps = cached
        with self._lock:
            self._plan_locks.pop(key, None)
        if progress is not None:
            progress(1.0, "done")
        return grasps  # type: ignore[return-value]

    def picking_order(self, name: str | None, planner: str) -> str:
        """The Planner panel's picking-order text of the scene's last plan by ``planner``."""
        with self._lock:
            reports = self._reports.get((name, planner), ()) if name is not None else ()
        return picking_order_markdown(reports, planner)

    @property
    def plan_cache_bytes(self) -> int:
        """Bytes the cached planner runs hold."""
        return self._plans.nbytes

    def feature_context(self, name: str):
        """The scene's precomputed images, gradients and KD-tree (cached per scene)."""
        from core.planners.edge_pairs import filtered_depth, prepare_context

        context = self._contexts.get(name)
        if context is None:
            scene = self.catalog.load(name)
            context = prepare_context(scene, filtered_depth(scene, self.planner_config), self.planner_config.features)
            self._contexts.put(name, context)
        return context

    def explain(self, name: str, grasps: GraspSet, key: str) -> Explanation:
        """Everything the inspector shows for one candidate of a catalogue scene."""
        from core.planners.edge_pairs import explain

        scene = self.catalog.load(name)
        if not uses_edge_pairs(grasps.planner):
            with self._lock:
                reports = self._reports.get((name, grasps.planner), ())
            return planner_explanation(grasps, key, reports, scene.table_z)
        data = explain(scene, grasps, key, self.planner_config, context=self.feature_context(name))
        return Explanation.from_core(data, table_z=scene.table_z, rgb=scene.rgb)

    def _model(self, ranker: str) -> object | None:
        """The loaded model of a registered ranker (None for the heuristic)."""
        from core.ranking import load_model

        if ranker == HEURISTIC:
            return None
        model = self._loaded_models.get(ranker)
        if model is None:
            with self._lock:
                path = self._models.get(ranker)
            if path is None:
                raise ValueError(f"Ranker: unknown model {ranker!r}")
            model = load_model(path)
            self._loaded_models.put(ranker, model)
        return model

    def _explanation(self, name: str, grasps: GraspSet, key: str) -> tuple[Explanation, npt.NDArray[np.uint8] | None]:
        """A candidate's explanation and pair image (cached per scene and key: a pair's
        explanation depends only on the scene and its two pixels)."""
        from app.plots import pair_image

        cached = self._explained.get((name, key))
        if cached is not None:
            return cached  # type: ignore[return-value]
        with self._lock:
            running = self._explaining.get((name, key))
        if running is not None and running.running():  # being prefetched now: wait rather than compute twice
            return running.result()
        explanation = self.explain(name, grasps, key)
        cached = (explanation, pair_image(explanation))
        self._explained.put((name, key), cached)
        return cached

    def prefetch(self, name: str, grasps: GraspSet, keys: list[str]) -> None:
        """Explain these candidates in the background (the ones likely selected next), so
        their inspector is ready when the labeler gets there."""
        for key in keys:
            with self._lock:
                if len(self._explaining) >= MAX_PREFETCH:
                    return  # keys come faster than explanations: the selections compute their own
                if (name, key) in self._explaining or self._explained.get((name, key)) is not None:
                    continue
                future: Future = Future()
                self._explaining[(name, key)] = future

            def work(key: str = key, future: Future = future) -> None:
                future.set_running_or_notify_cancel()
                try:
                    done = self._explained.get((name, key))
                    if done is not None:  # a selection got there first
                        future.set_result(done)
                        return
                    explanation = self.explain(name, grasps, key)
                    from app.plots import pair_image

                    result = (explanation, pair_image(explanation))
                    self._explained.put((name, key), result)
                    future.set_result(result)
                except Exception as exc:  # the selection computes it again and reports the error
                    future.set_exception(exc)
                finally:
                    with self._lock:
                        self._explaining.pop((name, key), None)

            self._explain_pool.submit(work)

    def inspect(self, name: str, grasps: GraspSet, index: int, ranker: str) -> InspectorView:
        """The inspector's content for candidate ``index`` under ``ranker`` (cached)."""
        key = str(grasps.keys[index])
        explanation, image = self._explanation(name, grasps, key)
        model = self._model(ranker)
        # The heuristic and the models score the 42 edge-pair features; other planners' sets have none.
        breakdown = breakdown_of(ranker, model, grasps.features[index], grasps.feature_names) if uses_edge_pairs(grasps.planner) else None
        return InspectorView(explanation, breakdown, image)

    def figures(self, name: str, grasps: GraspSet, key: str) -> list:
        """The inspector's plots of one candidate (plotly figures, cached per scene and key)."""
        from app.plots import explanation_figures

        figures = self._figures.get((name, key))
        if figures is None:
            figures = explanation_figures(self._explanation(name, grasps, key)[0])
            self._figures.put((name, key), figures)
        return figures  # type: ignore[return-value]

    # ------------------------------------------------------------------ labels

    def store_name(self, name: str) -> str:
        """The name the label store knows a catalogue scene by (its identity's name)."""
        return self.catalog.identity(name).name

    def ensure_registered(self, name: str, grasps: GraspSet) -> str:
        """Record the scene (its identity) and these candidates in the store, once; returns
        the scene's store name.

        Called before the first write of a scene's labels: opening a scene writes nothing.
        """
        identity = self.catalog.identity(name)
        if len(grasps) == 0:
            return identity.name
        marker = (identity.name, f"{grasps.keys[0]}/{len(grasps)}")
        with self._lock:
            if marker in self._registered:
                return identity.name
        self.store.register_identity(identity)
        self.store.add_candidates(identity.name, grasps.planner, grasps)
        with self._lock:
            self._registered.add(marker)
        return identity.name

    def label_records(self, name: str | None) -> dict[str, tuple[int, str]]:
        """Current labels of a catalogue scene: key -> (value, winning source)."""
        if name is None:
            return {}
        store_name = self.store_name(name)
        if not self.store.has_scene(store_name):
            return {}
        return {key: (rec.value, rec.source) for key, rec in self.store.current_label_records(store_name).items()}

    def label_record(self, name: str, key: str) -> tuple[int, str] | None:
        """One candidate's current label of a catalogue scene: (value, winning source), or None."""
        store_name = self.store_name(name)
        if not self.store.has_scene(store_name):
            return None
        record = self.store.current_label(store_name, key)
        return None if record is None else (record.value, record.source)

    def label_sources(self, name: str | None, key: str) -> dict[str, tuple[int, str]]:
        """A candidate's label per source: source -> (value, labeler)."""
        if name is None:
            return {}
        store_name = self.store_name(name)
        if not self.store.has_scene(store_name):
            return {}
        return {s: (r.value, r.labeler) for s, r in self.store.label_sources(store_name, key).items()}

    # ------------------------------------------------------------------ training

    def train(self, progress: Callable[[float], None] | None = None, save: str | None = None) -> TrainReport:
        """Train on every label in the store, save the model beside it and offer it.

        The comparison and the choice are ``core.ranking.selection.select_ranker``'s, as
        for `grasplab train STORE`: leave-one-scene-out from 3 labeled scenes on, else
        training fit only; ``save`` is the ranker to save (None: the best held-out).
        """
        from labeling.train import model_path_for, train_from_store

        result = train_from_store(
            self.store, self.planner_config, self.catalog.roots(), model_path_for(self.config.db),
            progress=progress, save=save,
        )
        name = self.register_model(result.model_path)
        return train_report_record(result.report, name, picked=save is not None)

    # ------------------------------------------------------------------ simulation

    def _sim_backend(self):
        from sim.backends import Backend

        with self._lock:
            if self._backend is None:
                self._backend = Backend(workers=SIM_WORKERS)
            return self._backend

    def run_in_worker(self, fn: Callable[..., object], *args: object, timeout: float = SIM_TIMEOUT_S) -> object:
        """``fn(*args)`` in a worker process of the sim pool; a run past ``timeout`` has its worker replaced."""
        backend = self._sim_backend()
        return backend.result(backend.submit(fn, *args), timeout=timeout)

    def simulate(self, name: str, T_world_grasp: npt.NDArray[np.float64], width: float, mode: str,
                 kind: str = "two_finger"):
        """Run one grasp of a catalogue scene in a worker process on its ``kind``'s hand; return its
        GraspOutcome (every hand runs floating or on the arm)."""
        from sim.execute_kinds import simulate_candidate

        scene = self.catalog.load(name)
        path = self.catalog.path(name)
        scene_dir = path if path.is_dir() else None
        return self.run_in_worker(
            simulate_candidate, scene, kind, T_world_grasp, width, mode, SIM_SEED, scene_dir, "auto", True
        )

    def close(self) -> None:
        self._explain_pool.shutdown(wait=False, cancel_futures=True)
        if self._backend is not None:
            self._backend.close()
        self.store.close()


def train_report_record(report: SelectionReport, model_name: str, picked: bool) -> TrainReport:
    """The typed record of a ``core.ranking.selection.TrainReport`` offered as ``model_name``."""
    rows = tuple(
        TrainRow(r.ranker, float(r.ndcg_mean), float(r.ndcg_std), float(r.top1_precision), float(r.fit_seconds))
        for r in report.rows
    )
    return TrainReport(
        rows=rows, cross_validated=bool(report.cross_validated), selected=str(report.chosen),
        model_name=model_name, n_scenes=int(report.n_scenes), n_candidates=int(report.n_candidates),
        note=str(report.note), best=None if report.best is None else str(report.best), picked=picked,
    )
