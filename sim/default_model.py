"""The shipped default ranker, trained on its own hard examples (issue 11 §3).

Pipeline (``make model`` runs it from scratch, ``scripts/make_default_model.py``):

1. **Scenes.** ``scenes_per_kind`` single / packed / pile scenes from
   :func:`sim.scenegen.generate_scene`, written as scene folders under
   ``build_dir/scenes``. Scene ``i`` (over all kinds) uses seed ``seed`` (1000) and
   index ``first_index + i`` (10 000 + i), named ``train_<kind>_<index>``. Evaluation
   (``grasplab eval``) and the shipped scenes use seed 0 and indices from 0, so the
   random streams ``default_rng([seed, index])`` never meet. Objects come from the
   generator's catalogue (``random_urdfs`` 000–499 only; 500–999 are held out).
   Each scene is planned once (the edge-pair planner, pair-sample seed 0 as in
   ``plan`` and ``eval``) and its GraspSet kept in ``build_dir/plans``.
2. **Seed round.** Of each scene's prefilter-OK candidates, the heuristic's ``top_n``
   best and ``random_n`` drawn uniformly from the rest are sim-labeled.
3. **Hard-example rounds** (``rounds`` of them, at least 3). Train a ranker on every
   label so far; rank each training scene's prefilter-OK candidates with it; sim-label
   its ``picks_top_n`` best not yet labeled (its own top picks: what it would execute)
   and ``picks_spread_n`` drawn one from each of as many rank strata of the rest (so
   it keeps seeing the whole range); retrain. After the last round the final model's
   top pick of every scene is labeled too, so each round's model has a measured top-1
   success on the training scenes.
4. **Sim labels.** Each labeled candidate runs ``trials`` floating-hand trials under the
   seeded perturbations of :mod:`sim.perturb` (about 5 mm / 5°, friction ×[0.7, 1.3]),
   exactly as ``grasplab simlabel`` does; the success fraction becomes a 0/1/2 ``sim``
   label (:func:`sim.simlabel.label_from_fraction`) in the SQLite store
   ``build_dir/labels.sqlite``.
5. **Training.** Every round compares NDCGRankSVM over the ``C`` grid and both feature
   sets (``thesis``: the 42; ``thesis+clearance``: with the swept-volume extension) by
   grouped ``cv_folds``-fold cross-validation over whole scenes
   (:mod:`core.ranking.group_cv`), and refits the best on all labels. The model file
   records its feature set; the card (``.md`` beside it) shows NDCG@10 and top-1
   success per round.

Whether the model becomes the *default* is decided afterwards, on the held-out
evaluation (``scripts/decide_default.py``, :mod:`core.ranking.default`).

Work is one worker task per scene (a local process pool with ``workers`` processes);
results are read back in submission order, so the model is the same for any number
of workers.
"""

from __future__ import annotations

import json
import logging
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.features.registry import THESIS, THESIS_CLEARANCE
from core.ranking.default import DEFAULT_MODEL_FILE as DEFAULT_MODEL_PATH
from sim.scenegen import SCENE_KINDS
from sim.simlabel import SIM_SOURCE, SimLabelConfig

logger = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_BUILD_DIR = REPO_ROOT / "build" / "default_model"
TRAIN_SEED = 1000  # eval and the shipped scenes use seed 0
TRAIN_FIRST_INDEX = 10_000  # eval rounds and shipped scenes use indices from 0
PLANNER_SEED = 0  # the pair sample of `grasplab plan` and `eval`
SELECTION_STREAM = 7  # extra word of the random-pick streams, apart from the scene's own
LABELER = "sim-default-model"
MIN_GROUP_SIZE = 2  # a scene needs two labeled candidates to be ranked (core.ranking.dataset)
C_GRID = (1.0, 10.0, 100.0)  # around NDCGRankSVM's default C = 10 (core/ranking/ndcg_svm.py)
FEATURE_SETS = (THESIS, THESIS_CLEARANCE)
MIN_ROUNDS = 3  # issue 11 §3: at least three hard-example rounds
SIM_RESULTS = "sim_results.json"  # scene -> key -> successful trials, for benchmarks/bench_label_efficiency.py


@dataclass(frozen=True)
class DefaultModelConfig:
    """Settings of the default-model pipeline.

    Attributes:
        scenes_per_kind: training scenes of each kind, in ``SCENE_KINDS`` order.
        seed: base seed of the scenes, the random picks and the perturbations.
        first_index: index of the first training scene.
        top_n: seed round, prefilter-OK candidates labeled in heuristic rank order.
        random_n: seed round, further prefilter-OK candidates drawn uniformly.
        rounds: hard-example rounds after the seed round.
        picks_top_n: each hard round, the model's best candidates not yet labeled.
        picks_spread_n: each hard round, one draw from each of this many rank strata
            of the remaining unlabeled prefilter-OK candidates.
        trials: perturbed floating-hand trials per candidate.
        workers: local worker processes.
        C: NDCGRankSVM trade-offs compared each round.
        feature_sets: feature sets compared each round.
        cv_folds: grouped folds (whole scenes) of the comparison.
        build_dir: scenes, plans, the label store and the summary go here (wiped first).
        model_path: where the model JSON is written (the card goes beside it, ``.md``).
    """

    scenes_per_kind: tuple[int, int, int] = (20, 20, 20)
    seed: int = TRAIN_SEED
    first_index: int = TRAIN_FIRST_INDEX
    top_n: int = 8
    random_n: int = 4
    rounds: int = MIN_ROUNDS
    picks_top_n: int = 5
    picks_spread_n: int = 1
    trials: int = 4
    workers: int = 2
    C: tuple[float, ...] = C_GRID
    feature_sets: tuple[str, ...] = FEATURE_SETS
    cv_folds: int = 5
    build_dir: Path = DEFAULT_BUILD_DIR
    model_path: Path = DEFAULT_MODEL_PATH
    simlabel: SimLabelConfig = field(init=False)

    def __post_init__(self) -> None:
        if len(self.scenes_per_kind) != len(SCENE_KINDS) or min(self.scenes_per_kind) < 0:
            raise ValueError(
                f"DefaultModelConfig.scenes_per_kind: expected {len(SCENE_KINDS)} counts >= 0, "
                f"got {self.scenes_per_kind}"
            )
        if sum(self.scenes_per_kind) < self.cv_folds:
            raise ValueError(
                f"DefaultModelConfig.scenes_per_kind: {sum(self.scenes_per_kind)} scenes in all, "
                f"fewer than cv_folds = {self.cv_folds}"
            )
        if self.cv_folds < 2:
            raise ValueError(f"DefaultModelConfig.cv_folds: expected at least 2, got {self.cv_folds}")
        for name in ("top_n", "random_n", "first_index", "rounds", "picks_top_n", "picks_spread_n"):
            if getattr(self, name) < 0:
                raise ValueError(f"DefaultModelConfig.{name}: expected >= 0, got {getattr(self, name)}")
        if self.top_n + self.random_n < MIN_GROUP_SIZE:
            raise ValueError(f"DefaultModelConfig.top_n: top_n + random_n must be at least {MIN_GROUP_SIZE}")
        if self.rounds and self.picks_top_n < 1:
            raise ValueError("DefaultModelConfig.picks_top_n: a hard round needs at least 1 pick")
        if not self.C or any(not c > 0 for c in self.C):
            raise ValueError(f"DefaultModelConfig.C: expected one or more values > 0, got {self.C}")
        unknown = [name for name in self.feature_sets if name not in FEATURE_SETS]
        if not self.feature_sets or unknown:
            raise ValueError(f"DefaultModelConfig.feature_sets: expected some of {FEATURE_SETS}, got {self.feature_sets}")
        # trials and workers are checked by SimLabelConfig.
        simlabel = SimLabelConfig(trials=self.trials, workers=self.workers, seed=self.seed, labeler=LABELER)
        object.__setattr__(self, "simlabel", simlabel)

    def scene_plan(self) -> list[tuple[str, int]]:
        """(kind, index) of every training scene, in order."""
        kinds = [kind for kind, count in zip(SCENE_KINDS, self.scenes_per_kind) for _ in range(count)]
        return [(kind, self.first_index + i) for i, kind in enumerate(kinds)]


def scene_name(kind: str, index: int) -> str:
    """The name of a training scene, e.g. ``train_pile_10040``."""
    return f"train_{kind}_{index:05d}"


# --------------------------------------------------------------------------- picks


def ok_rank_order(grasps: Any, scores: npt.ArrayLike) -> list[int]:
    """Prefilter-OK candidate indices by descending score (ties by key): what a ranker executes.

    The head of :func:`core.grasps.rank_order`, which puts every OK candidate first.
    """
    from core.grasps import Prefilter, rank_order

    order = rank_order(scores, grasps.prefilter, grasps.keys)
    return [int(i) for i in order[np.asarray(grasps.prefilter)[order] == Prefilter.OK]]


def select_candidates(grasps: Any, top_n: int, random_n: int, seed: int, index: int) -> list[int]:
    """Seed round: the ``top_n`` best prefilter-OK by ``grasps.scores``, then ``random_n`` others.

    Args:
        grasps: the planner's GraspSet (N candidates).
        top_n: best prefilter-OK candidates by score.
        random_n: prefilter-OK candidates drawn uniformly, without replacement, from the rest.
        seed: base seed; the draw uses ``default_rng([seed, index, SELECTION_STREAM])``.
        index: the scene's index.

    Returns:
        Candidate indices, the top ones in rank order, then the random ones ascending.
    """
    ranked = ok_rank_order(grasps, grasps.scores)
    top, rest = ranked[:top_n], ranked[top_n:]
    rng = np.random.default_rng([seed, index, SELECTION_STREAM])
    drawn = rng.choice(len(rest), size=min(random_n, len(rest)), replace=False) if rest else []
    return top + sorted(rest[int(j)] for j in drawn)


def hard_picks(
    grasps: Any, scores: npt.ArrayLike, labeled: set[str], top_n: int, spread_n: int, seed: int, index: int, round_: int
) -> list[int]:
    """A hard round's picks: the model's ``top_n`` best unlabeled, then one from each of ``spread_n`` strata.

    Args:
        grasps: the scene's GraspSet.
        scores: (N,) the current model's scores.
        labeled: keys labeled already (never picked again).
        top_n: best unlabeled prefilter-OK candidates by ``scores``.
        spread_n: the remaining unlabeled prefilter-OK ranks are cut into this many equal
            strata; one is drawn uniformly from each (``default_rng([seed, index,
            SELECTION_STREAM, round_])``).
        seed, index, round_: the draw's stream.

    Returns:
        Candidate indices: the top ones in rank order, then the strata draws best first.
    """
    ranked = [i for i in ok_rank_order(grasps, scores) if str(grasps.keys[i]) not in labeled]
    top, rest = ranked[:top_n], ranked[top_n:]
    rng = np.random.default_rng([seed, index, SELECTION_STREAM, round_])
    spread = []
    for stratum in np.array_split(np.arange(len(rest)), min(spread_n, len(rest))) if rest else []:
        spread.append(rest[int(rng.choice(stratum))])
    return top + spread


# --------------------------------------------------------------------------- worker tasks


@dataclass(frozen=True)
class PreparedScene:
    """A generated, saved and planned training scene (what a worker returns).

    Attributes:
        name, kind, index: the scene.
        folder: the scene folder, or None when generation failed.
        plan_path: the planner's GraspSet (``.npz``), or None.
        n_objects: objects in the scene.
        n_candidates: candidates the planner proposed.
        n_prefilter_ok: of those, prefilter OK.
        error: why the scene is skipped, or "".
    """

    name: str
    kind: str
    index: int
    folder: str | None = None
    plan_path: str | None = None
    n_objects: int = 0
    n_candidates: int = 0
    n_prefilter_ok: int = 0
    error: str = ""


def prepare_scene(kind: str, index: int, config: DefaultModelConfig) -> PreparedScene:
    """Generate, save and plan one training scene (runs in a worker)."""
    from core.grasps import Prefilter
    from core.planners import DEFAULT_PLANNER, get_planner
    from core.scene_io import save_scene
    from sim.bullet import stdout_to_stderr
    from sim.scenegen import SceneGenConfig, SceneGenerationError, generate_scene

    name = scene_name(kind, index)
    with stdout_to_stderr():
        try:
            scene = generate_scene(SceneGenConfig(kind=kind), seed=config.seed, index=index, name=name)
        except SceneGenerationError as exc:
            return PreparedScene(name, kind, index, error=str(exc))
        folder = save_scene(scene, config.build_dir / "scenes" / name)
    grasps = get_planner(DEFAULT_PLANNER).plan(scene, seed=PLANNER_SEED)
    n_ok = int(np.sum(grasps.prefilter == Prefilter.OK))
    (config.build_dir / "plans").mkdir(parents=True, exist_ok=True)
    plan_path = grasps.save_npz(config.build_dir / "plans" / f"{name}.npz")
    error = "" if n_ok >= MIN_GROUP_SIZE else f"{n_ok} prefilter-OK candidate(s)"
    return PreparedScene(name, kind, index, str(folder), str(plan_path), len(scene.objects), len(grasps), n_ok, error)


def label_keys(prepared: PreparedScene, keys: list[str], config: DefaultModelConfig) -> list[Any]:
    """Sim-label some candidates of one prepared scene (runs in a worker); CandidateTrials per key."""
    from core.grasps import GraspSet
    from sim.simlabel import run_candidate_trials

    assert prepared.folder is not None and prepared.plan_path is not None
    grasps = GraspSet.load_npz(prepared.plan_path)
    rows = [grasps.index_of(key) for key in keys]
    candidates = [(str(grasps.keys[i]), grasps.T_world_grasp[i], float(grasps.width[i])) for i in rows]
    return run_candidate_trials(prepared.folder, prepared.name, candidates, config.simlabel)


# --------------------------------------------------------------------------- driver


@dataclass
class LabelBook:
    """Every sim result so far: scene -> key -> successful trials (of ``trials``)."""

    trials: int
    successes: dict[str, dict[str, int]] = field(default_factory=dict)
    reasons: dict[str, int] = field(default_factory=dict)

    def labeled(self, scene: str) -> set[str]:
        return set(self.successes.get(scene, {}))

    def fraction(self, scene: str, key: str) -> float:
        return self.successes[scene][key] / self.trials

    def n_labels(self) -> int:
        return sum(len(keys) for keys in self.successes.values())


def training_data(plans: dict[str, Any], book: LabelBook, config: DefaultModelConfig, feature_set: str) -> Any:
    """The labels so far as ranking data: rows = labeled candidates, groups = scenes."""
    from core.features.registry import feature_columns
    from core.ranking.dataset import TrainingData
    from sim.simlabel import label_from_fraction

    X, y, groups, keys = [], [], [], []
    names: tuple[str, ...] = ()
    for scene, grasps in plans.items():
        labeled = book.successes.get(scene, {})
        if len(labeled) < MIN_GROUP_SIZE:
            continue
        columns = feature_columns(grasps.feature_names, feature_set)
        names = tuple(grasps.feature_names[c] for c in columns)
        rows = [grasps.index_of(key) for key in sorted(labeled)]
        X.append(grasps.features[np.ix_(rows, columns)].astype(np.float64))
        y += [label_from_fraction(labeled[key] / book.trials, config.simlabel) for key in sorted(labeled)]
        groups += [scene] * len(rows)
        keys += sorted(labeled)
    return TrainingData(
        X=np.concatenate(X), y=np.asarray(y, dtype=np.int64), groups=np.asarray(groups), keys=np.asarray(keys),
        feature_names=names, source=f"{config.build_dir} ({feature_set})",
    )


@dataclass(frozen=True)
class RoundFit:
    """One round's choice: the refitted model and the comparison table it won."""

    model: Any
    feature_set: str
    C: float
    rows: tuple[dict[str, Any], ...]
    cv_ndcg: float
    cv_top1: float


def fit_round(plans: dict[str, Any], book: LabelBook, config: DefaultModelConfig) -> RoundFit:
    """Compare (feature set, C) by grouped CV, refit the best on every label."""
    from core.ranking import NDCG_K, NDCGRankSVM
    from core.ranking.group_cv import group_kfold_rows

    table: list[tuple[str, float, Any]] = []
    best: tuple[float, float, str, float] | None = None
    for feature_set in config.feature_sets:
        data = training_data(plans, book, config, feature_set)
        rankers = {f"ndcg C={c:g} [{feature_set}]": NDCGRankSVM(C=c, k=NDCG_K) for c in config.C}
        rows = group_kfold_rows(rankers, data.X, data.y, data.groups, list(data.feature_names), config.cv_folds)
        for c, row in zip(config.C, rows):
            table.append((feature_set, c, row))
            key = (row.ndcg_mean, row.top1_precision, feature_set, c)
            if best is None or key[:2] > best[:2]:
                best = key
    assert best is not None
    ndcg, top1, feature_set, C = best
    data = training_data(plans, book, config, feature_set)
    model = NDCGRankSVM(C=C, k=NDCG_K).fit(data.X, data.y, data.groups, feature_names=list(data.feature_names))
    model.feature_set_ = feature_set
    rows = tuple(
        {"feature_set": fs, "C": c, "ndcg_mean": row.ndcg_mean, "ndcg_std": row.ndcg_std,
         "top1_precision": row.top1_precision, "n_scored": row.n_scored}
        for fs, c, row in table
    )
    return RoundFit(model, feature_set, C, rows, ndcg, top1)


def top1_success(plans: dict[str, Any], scores: dict[str, npt.NDArray[np.float64]], book: LabelBook) -> dict[str, Any]:
    """Mean sim success fraction of each scene's top-1 prefilter-OK pick, overall and per kind.

    Every top pick must be labeled (the pipeline labels it before asking).
    """
    per_kind: dict[str, list[float]] = {}
    for scene, grasps in plans.items():
        order = ok_rank_order(grasps, scores[scene])
        if not order:
            continue
        kind = scene.split("_")[1]
        per_kind.setdefault(kind, []).append(book.fraction(scene, str(grasps.keys[order[0]])))
    values = [v for vs in per_kind.values() for v in vs]
    return {
        "all": float(np.mean(values)) if values else float("nan"),
        **{kind: float(np.mean(vs)) for kind, vs in sorted(per_kind.items())},
        "n_scenes": len(values),
    }


class _Labeler:
    """Runs the sim trials of picks over the backend and writes them to the store and the book."""

    def __init__(self, backend: Any, store: Any, book: LabelBook, prepared: dict[str, PreparedScene],
                 plans: dict[str, Any], config: DefaultModelConfig):
        self.backend, self.store, self.book = backend, store, book
        self.prepared, self.plans, self.config = prepared, plans, config

    def label(self, picks: dict[str, list[int]], desc: str) -> int:
        from tqdm import tqdm

        from core.planners import DEFAULT_PLANNER
        from sim.simlabel import label_from_fraction

        jobs = []
        for scene, indices in picks.items():
            grasps = self.plans[scene]
            keys = [str(grasps.keys[i]) for i in indices if str(grasps.keys[i]) not in self.book.labeled(scene)]
            if keys:
                jobs.append((scene, keys, self.backend.submit(label_keys, self.prepared[scene], keys, self.config)))
        done = 0
        with tqdm(total=len(jobs), desc=desc, unit="scene", file=sys.stderr) as bar:
            for scene, keys, handle in jobs:
                trials = self.backend.result(handle)
                grasps = self.plans[scene]
                self.store.add_candidates(scene, DEFAULT_PLANNER, grasps.subset([grasps.index_of(k) for k in keys]))
                labels = {}
                for result in trials:
                    self.book.successes.setdefault(scene, {})[result.key] = result.successes
                    labels[result.key] = label_from_fraction(result.successes / self.config.trials, self.config.simlabel)
                    for reason in result.reasons:
                        self.book.reasons[reason] = self.book.reasons.get(reason, 0) + 1
                self.store.label_many(scene, labels, LABELER, source=SIM_SOURCE)
                done += len(keys)
                bar.update(1)
        return done


def _prepare_all(backend: Any, config: DefaultModelConfig) -> list[PreparedScene]:
    from tqdm import tqdm

    handles = [backend.submit(prepare_scene, kind, index, config) for kind, index in config.scene_plan()]
    prepared = []
    with tqdm(total=len(handles), desc="scenes", unit="scene", file=sys.stderr) as bar:
        for handle in handles:
            prepared.append(backend.result(handle))
            bar.update(1)
    return prepared


def build_default_model(config: DefaultModelConfig | None = None) -> dict[str, Any]:
    """Run the whole pipeline from scratch; write the model, its card and ``build_dir/summary.json``.

    Returns:
        The JSON-ready summary (config, per-scene rows, rounds, timings).
    """
    from core.grasps import GraspSet
    from core.ranking import save_model, score_grasps
    from core.scene_io import scene_identity
    from labeling.store import LabelStore
    from sim.backends import Backend

    config = config or DefaultModelConfig()
    if config.build_dir.exists():
        shutil.rmtree(config.build_dir)
    config.build_dir.mkdir(parents=True)
    started = time.perf_counter()
    seconds: dict[str, float] = {}
    book = LabelBook(config.trials)
    rounds: list[dict[str, Any]] = []
    with Backend(config.workers) as backend, LabelStore(config.build_dir / "labels.sqlite") as store:
        prepared_list = _prepare_all(backend, config)
        for p in prepared_list:
            if p.error:
                logger.warning("scene %s skipped: %s", p.name, p.error)
        prepared = {p.name: p for p in prepared_list if not p.error}
        plans = {name: GraspSet.load_npz(p.plan_path) for name, p in prepared.items()}  # type: ignore[arg-type]
        for p in prepared.values():
            store.register_identity(scene_identity(Path(p.folder)))  # type: ignore[arg-type]
        seconds["scenes"] = time.perf_counter() - started
        labeler = _Labeler(backend, store, book, prepared, plans, config)

        step = time.perf_counter()
        labeler.label(
            {name: select_candidates(g, config.top_n, config.random_n, config.seed, prepared[name].index)
             for name, g in plans.items()},
            "seed round",
        )
        heuristic = {name: np.asarray(g.scores) for name, g in plans.items()}
        rounds.append({"round": 0, "ranker": "heuristic", "labels_before_fit": 0, "labels": book.n_labels(),
                       "top1_success": top1_success(plans, heuristic, book)})
        seconds["seed_round"] = time.perf_counter() - step
        fit = None
        rounds_started = time.perf_counter()
        for round_ in range(1, config.rounds + 2):
            step = time.perf_counter()
            n_before = book.n_labels()
            fit = fit_round(plans, book, config)
            scores = {name: score_grasps(fit.model, g) for name, g in plans.items()}
            final = round_ == config.rounds + 1
            if final:  # measure the final model's own top pick; no more training
                picks = {name: ok_rank_order(g, scores[name])[:1] for name, g in plans.items()}
            else:  # its top pick is the first of its picks unless it is labeled already
                picks = {
                    name: hard_picks(g, scores[name], book.labeled(name), config.picks_top_n, config.picks_spread_n,
                                     config.seed, prepared[name].index, round_)
                    for name, g in plans.items()
                }
            labeler.label(picks, "final check" if final else f"round {round_}")
            rounds.append({
                "round": round_, "ranker": f"ndcg C={fit.C:g} [{fit.feature_set}]", "feature_set": fit.feature_set,
                "C": fit.C, "labels_before_fit": n_before, "labels": book.n_labels(), "cv_ndcg": fit.cv_ndcg,
                "cv_top1_precision": fit.cv_top1, "cv": list(fit.rows), "top1_success": top1_success(plans, scores, book),
                "seconds": round(time.perf_counter() - step, 1),
            })
            logger.info("round %d: %s, CV NDCG@10 %.3f, top-1 success %.3f", round_, rounds[-1]["ranker"],
                        fit.cv_ndcg, rounds[-1]["top1_success"]["all"])
        seconds["rounds"] = time.perf_counter() - rounds_started
    assert fit is not None
    config.model_path.parent.mkdir(parents=True, exist_ok=True)
    save_model(fit.model, config.model_path)
    seconds["total"] = time.perf_counter() - started
    scenes = [_scene_row(p, book) for p in prepared_list]
    summary = {
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(config).items() if k != "simlabel"}
        | {"label_rule": {"good_fraction": config.simlabel.good_fraction, "fair_fraction": config.simlabel.fair_fraction},
           "perturbation": asdict(config.simlabel.perturbation), "planner_seed": PLANNER_SEED},
        "scenes": scenes,
        "rounds": rounds,
        "selected": rounds[-1]["ranker"],
        "feature_set": fit.feature_set,
        "n_labels": book.n_labels(),
        "reasons": dict(sorted(book.reasons.items())),
        "seconds": {k: round(v, 1) for k, v in seconds.items()},
    }
    (config.build_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    (config.build_dir / SIM_RESULTS).write_text(json.dumps({"trials": book.trials, "successes": book.successes}))
    config.model_path.with_suffix(".md").write_text(model_card(summary))
    return summary


def _scene_row(p: PreparedScene, book: LabelBook) -> dict[str, Any]:
    from sim.simlabel import label_from_fraction

    row: dict[str, Any] = {"scene": p.name, "kind": p.kind, "index": p.index}
    if p.error or p.name not in book.successes:
        return {**row, "skipped": p.error or "no labels"}
    values = [label_from_fraction(s / book.trials) for s in book.successes[p.name].values()]
    return {**row, "objects": p.n_objects, "candidates": p.n_candidates, "prefilter_ok": p.n_prefilter_ok,
            "labeled": len(values), "labels": {str(v): values.count(v) for v in (0, 1, 2)}}


def _label_totals(scenes: list[dict[str, Any]]) -> dict[str, dict[str, int]]:
    totals: dict[str, dict[str, int]] = {}
    for row in scenes:
        if "labels" not in row:
            continue
        kind = totals.setdefault(row["kind"], {"scenes": 0, "0": 0, "1": 0, "2": 0})
        kind["scenes"] += 1
        for label, count in row["labels"].items():
            kind[label] += count
    return totals


def _pct(value: float) -> str:
    return "–" if value != value else f"{100 * value:.1f} %"


def model_card(summary: dict[str, Any]) -> str:
    """The Markdown model card of a pipeline summary (data, label rule, rounds)."""
    c = summary["config"]
    totals = _label_totals(summary["scenes"])
    skipped = [row for row in summary["scenes"] if "skipped" in row]
    rule = c["label_rule"]
    n_scenes = sum(c["scenes_per_kind"])
    lines = [
        "# Default ranker (`models/default_ranker.json`)",
        "",
        f"`NDCGRankSVM` (seed 001 §3.5) on feature set `{summary['feature_set']}`, trained on sim labels of "
        f"generated scenes in {len(summary['rounds']) - 1} rounds of its own hard examples. Whether `plan`, "
        "`serve` and `eval` use it by default is decided on the held-out evaluation: see `models/default.json`.",
        "Reproduce from scratch with `make model` (`scripts/make_default_model.py`, pipeline in `sim/default_model.py`).",
        "",
        "## Data",
        "",
        f"- Scenes: {n_scenes} generated ({', '.join(f'{n} {k}' for k, n in zip(SCENE_KINDS, c['scenes_per_kind']))}), "
        f"seed {c['seed']}, indices {c['first_index']}–{c['first_index'] + n_scenes - 1}, named `train_<kind>_<index>`. "
        "Evaluation and the shipped scenes use seed 0 and indices from 0: disjoint.",
        "- Objects: the generator's catalogue (`random_urdfs` 000–499 and the named pybullet_data objects; 500–999 held out).",
        f"- Seed round: per scene the heuristic's top {c['top_n']} prefilter-OK candidates and {c['random_n']} drawn "
        "uniformly from the other prefilter-OK ones.",
        f"- Hard rounds ({c['rounds']}): per scene the current model's {c['picks_top_n']} best unlabeled prefilter-OK "
        f"candidates and one from each of {c['picks_spread_n']} rank strata of the rest; after the last round, the "
        "final model's top pick.",
        f"- Skipped scenes: {len(skipped)}" + (f" ({', '.join(row['scene'] for row in skipped)})" if skipped else ""),
        "",
        "## Labels",
        "",
        f"Each candidate runs {c['trials']} floating-hand trials under seeded perturbations "
        f"(RMS translation {1000 * c['perturbation']['position_rms']:g} mm, "
        f"RMS rotation {np.degrees(c['perturbation']['angle_rms']):g}°, "
        f"friction ×U{tuple(c['perturbation']['friction_range'])}); "
        f"success fraction f → label 2 if f ≥ {rule['good_fraction']}, 1 if f ≥ {rule['fair_fraction']}, else 0.",
        "",
        "| kind | scenes | label 0 | label 1 | label 2 |",
        "|---|---|---|---|---|",
    ]
    for kind, row in totals.items():
        lines.append(f"| {kind} | {row['scenes']} | {row['0']} | {row['1']} | {row['2']} |")
    all_counts = {label: sum(row[label] for row in totals.values()) for label in ("0", "1", "2")}
    lines += [
        f"| all | {sum(r['scenes'] for r in totals.values())} | {all_counts['0']} | {all_counts['1']} | {all_counts['2']} |",
        "",
        "Trial outcomes: " + ", ".join(f"{reason} {n}" for reason, n in summary["reasons"].items()) + ".",
        "",
        "## Rounds",
        "",
        f"Each round compares NDCGRankSVM over C ∈ {{{', '.join(f'{v:g}' for v in c['C'])}}} and the feature sets "
        f"{', '.join(f'`{fs}`' for fs in c['feature_sets'])} by grouped {c['cv_folds']}-fold cross-validation "
        "over whole scenes and refits the best. *Top-1 success* is the mean sim success fraction of the ranker's "
        "own top pick on each training scene (picked before it was labeled).",
        "",
        "| round | ranker | labels it was fitted on | CV NDCG@10 | CV top-1 precision | top-1 success | single | packed | pile |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["rounds"]:
        t = r["top1_success"]
        cv_ndcg = f"{r['cv_ndcg']:.3f}" if "cv_ndcg" in r else "–"
        cv_top1 = f"{r['cv_top1_precision']:.3f}" if "cv_top1_precision" in r else "–"
        lines.append(
            f"| {r['round']} | {r['ranker']} | {r['labels_before_fit'] or '–'} | {cv_ndcg} | {cv_top1} | "
            f"{_pct(t['all'])} | {_pct(t.get('single', float('nan')))} | {_pct(t.get('packed', float('nan')))} | "
            f"{_pct(t.get('pile', float('nan')))} |"
        )
    last = summary["rounds"][-1]
    lines += ["", "The last round's comparison:", "",
              "| feature set | C | NDCG@10 mean ± std | top-1 precision | scored scenes |", "|---|---|---|---|---|"]
    for row in last.get("cv", []):
        lines.append(f"| {row['feature_set']} | {row['C']:g} | {row['ndcg_mean']:.3f} ± {row['ndcg_std']:.3f} | "
                     f"{row['top1_precision']:.3f} | {row['n_scored']} |")
    secs = summary["seconds"]
    lines += ["", f"{summary['n_labels']} labels in all. Wall time: {secs['total']:.0f} s with {c['workers']} workers "
              f"({secs['scenes']:.0f} s scenes and plans, {secs['seed_round']:.0f} s seed round).", ""]
    return "\n".join(lines)
