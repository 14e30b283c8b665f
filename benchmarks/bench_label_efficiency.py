"""Label efficiency: held-out NDCG@10 and top-1 success against the number of labels, by label order.

A labeler works through the training scenes in turn and labels one candidate per visit,
chosen by a strategy (``core.ranking.active``): *suggested* (the closest call among the
ranker's top 10 unlabeled, what the browser's "After a label: suggested" does),
*greedy* (the ranker's best unlabeled) or *random*. The ranker (NDCGRankSVM, C = 10)
refits after every ``refit_every`` labels, as the browser does in the background;
before its first fit the heuristic orders the candidates.

The labels are sim labels on ``make model``'s training scenes (``build/default_model``):
its own labels plus a dense pool, what a labeler sees in the browser's list (the
heuristic's best and a random draw of the other prefilter-OK candidates,
:func:`label_dense_pool`, labeled once and cached), each a success fraction over
perturbed floating trials. A third of the scenes (``i % 3 == held_out`` in name order)
is held out: the figures are the held-out scenes' mean NDCG@10 and the mean success
fraction of each held-out scene's top-1 pick, and each strategy's paired difference from
random order (mean ± standard error over the seeds).

Run ``make model`` first. Prints the tables and writes a PNG plot (``--plot``).
"""

from __future__ import annotations

import json
import os
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from core.grasps import GraspSet  # noqa: E402
from core.ranking import NDCGRankSVM  # noqa: E402
from core.ranking.active import STRATEGIES, next_by_strategy  # noqa: E402
from core.ranking.metrics import ndcg_at_k  # noqa: E402
from sim.default_model import DEFAULT_BUILD_DIR, SIM_RESULTS  # noqa: E402
from sim.simlabel import label_from_fraction  # noqa: E402

DENSE_POOL = "dense_pool.json"
DENSE_SEED_OFFSET = 1  # the dense pool's random draws are not the seed round's
COLOURS = {"suggested": (40, 140, 240), "disagree": (200, 60, 160), "mixed": (0, 110, 200), "greedy": (60, 170, 60), "random": (120, 120, 120)}  # BGR


@dataclass
class ScenePool:
    """The labeled candidates of one scene."""

    name: str
    X: np.ndarray  # (n, F) features
    fraction: np.ndarray  # (n,) sim success fraction
    label: np.ndarray  # (n,) 0/1/2
    heuristic: np.ndarray  # (n,) the planner's heuristic score


def load_pools(build_dir: Path, dense: dict[str, dict[str, list[int]]] | None = None) -> list[ScenePool]:
    """Each scene's sim-labeled candidates: ``make model``'s, plus the dense pool's when given.

    Args:
        build_dir: the default-model build.
        dense: scene -> key -> [successful trials, trials] (:func:`label_dense_pool`); None
            keeps ``make model``'s labels only.
    """
    results_path = build_dir / SIM_RESULTS
    if not results_path.is_file():
        raise SystemExit(f"{results_path}: missing; run `make model` first")
    results = json.loads(results_path.read_text())
    pools = []
    for scene in sorted(results["successes"]):
        outcomes = {key: (hits, results["trials"]) for key, hits in results["successes"][scene].items()}
        for key, (hits, trials) in (dense or {}).get(scene, {}).items():
            outcomes.setdefault(key, (hits, trials))
        if len(outcomes) < 5:
            continue
        grasps = GraspSet.load_npz(build_dir / "plans" / f"{scene}.npz")
        keys = sorted(outcomes)
        rows = [grasps.index_of(k) for k in keys]
        fraction = np.array([outcomes[k][0] / outcomes[k][1] for k in keys])
        pools.append(ScenePool(
            scene, grasps.features[rows].astype(np.float64), fraction,
            np.array([label_from_fraction(f) for f in fraction]), np.asarray(grasps.scores)[rows],
        ))
    return pools


def label_dense_pool(build_dir: Path, top: int, random_n: int, trials: int, workers: int) -> dict[str, dict[str, list[int]]]:
    """Sim-label what a labeler sees of each ``make model`` scene: the heuristic's ``top`` best
    prefilter-OK candidates and ``random_n`` more drawn at random from the other OK ones.

    ``make model``'s labels (its seed round, its hard rounds) are concentrated on good
    grasps; a label order can only be judged on a pool like the browser's list, where most
    candidates are not picked by any model. Candidates ``make model`` labeled keep their
    label; the others get ``trials`` perturbed floating trials, the first ``trials`` of the
    same seeded perturbations ``make model`` uses. Cached in ``build_dir/dense_pool.json``
    (rebuilt when the settings differ).

    Returns:
        scene -> key -> [successful trials, trials] of the newly labeled candidates.
    """
    from tqdm import tqdm

    from sim.backends import Backend
    from sim.default_model import DefaultModelConfig, PreparedScene, label_keys, select_candidates

    settings = {"top": top, "random": random_n, "trials": trials}
    cache = build_dir / DENSE_POOL
    if cache.is_file():
        stored = json.loads(cache.read_text())
        if stored.get("settings") == settings:
            return stored["successes"]
    results = json.loads((build_dir / SIM_RESULTS).read_text())
    config = DefaultModelConfig(trials=trials, workers=workers, build_dir=build_dir)
    jobs = []
    with Backend(workers) as backend:
        for scene in sorted(results["successes"]):
            grasps = GraspSet.load_npz(build_dir / "plans" / f"{scene}.npz")
            index = int(scene.rsplit("_", 1)[1])
            picks = select_candidates(grasps, top, random_n, config.seed + DENSE_SEED_OFFSET, index)
            keys = [str(grasps.keys[i]) for i in picks if str(grasps.keys[i]) not in results["successes"][scene]]
            prepared = PreparedScene(scene, scene.split("_")[1], index, str(build_dir / "scenes" / scene),
                                     str(build_dir / "plans" / f"{scene}.npz"))
            if keys:
                jobs.append((scene, backend.submit(label_keys, prepared, keys, config)))
        successes: dict[str, dict[str, list[int]]] = {}
        for scene, handle in tqdm(jobs, desc="dense pool", unit="scene", file=sys.stderr):
            successes[scene] = {r.key: [int(r.successes), trials] for r in backend.result(handle)}
    cache.write_text(json.dumps({"settings": settings, "successes": successes}))
    return successes


def held_out_figures(model: NDCGRankSVM | None, test: list[ScenePool]) -> tuple[float, float]:
    """Mean NDCG@10 (scenes with a label above 0) and mean top-1 success fraction of the test scenes."""
    ndcgs, top1 = [], []
    for pool in test:
        scores = pool.heuristic if model is None else model.decision_function(pool.X)
        if pool.label.max() > 0:
            ndcgs.append(ndcg_at_k(pool.label, scores, 10))
        top1.append(pool.fraction[int(np.argmax(scores))])
    return float(np.mean(ndcgs)), float(np.mean(top1))


def run_strategy(
    strategy: str, train: list[ScenePool], test: list[ScenePool], budgets: list[int], refit_every: int, seed: int,
    per_visit: int,
) -> list[tuple[float, float]]:
    rng = np.random.default_rng([seed, zlib.crc32(strategy.encode())])
    order = [train[i] for i in np.random.default_rng(seed).permutation(len(train))]  # same visits for every strategy
    labeled = {pool.name: np.zeros(len(pool.label), dtype=bool) for pool in train}
    model: NDCGRankSVM | None = None
    figures, n, visit = [], 0, 0
    while n < budgets[-1] and visit < len(order) * max(len(p.label) for p in train):
        pool = order[visit % len(order)]
        visit += 1
        for _ in range(per_visit):  # a labeler labels a few candidates of a scene, then opens the next
            scores = pool.heuristic if model is None else model.decision_function(pool.X)
            pick = next_by_strategy(strategy, scores, labeled[pool.name], rng=rng, reference=pool.heuristic)
            if pick is None or n >= budgets[-1]:
                break
            labeled[pool.name][pick] = True
            n += 1
            if n % refit_every == 0:
                model = refit(train, labeled) or model
            if n in budgets:
                figures.append(held_out_figures(model, test))
    return figures


def refit(train: list[ScenePool], labeled: dict[str, np.ndarray]) -> NDCGRankSVM | None:
    X, y, groups = [], [], []
    for pool in train:
        mask = labeled[pool.name]
        if mask.sum() >= 2:
            X.append(pool.X[mask])
            y.append(pool.label[mask])
            groups += [pool.name] * int(mask.sum())
    if not X:
        return None
    y_all = np.concatenate(y)
    if not any(np.unique(v).size > 1 for v in y):
        return None
    return NDCGRankSVM(C=10.0).fit(np.concatenate(X), y_all, np.asarray(groups))


def draw_plot(results: dict[str, np.ndarray], budgets: list[int], path: Path) -> None:
    import cv2

    width, height, left, top, gap = 420, 260, 60, 40, 40
    image = np.full((top + height + 70, 2 * (left + width) + gap, 3), 255, np.uint8)
    for panel, (title, column) in enumerate((("held-out NDCG@10", 0), ("held-out top-1 success", 1))):
        x0 = panel * (left + width + gap) + left
        cv2.putText(image, title, (x0, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
        values = np.concatenate([r[:, column] for r in results.values()])
        lo, hi = float(values.min()) - 0.02, float(values.max()) + 0.02
        cv2.rectangle(image, (x0, top), (x0 + width, top + height), (0, 0, 0), 1)
        for tick in np.linspace(lo, hi, 5):
            y = int(top + height - (tick - lo) / (hi - lo) * height)
            cv2.putText(image, f"{tick:.2f}", (x0 - 52, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1)
        xs = np.log2(np.asarray(budgets, dtype=float))
        px = x0 + (xs - xs[0]) / (xs[-1] - xs[0]) * width
        for b, x in zip(budgets, px):
            cv2.putText(image, str(b), (int(x) - 10, top + height + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1)
        for strategy, r in results.items():
            py = top + height - (r[:, column] - lo) / (hi - lo) * height
            points = np.stack([px, py], axis=1).astype(np.int32)
            cv2.polylines(image, [points], False, COLOURS[strategy], 2)
        cv2.putText(image, "labels (log scale)", (x0 + width // 2 - 60, top + height + 40), cv2.FONT_HERSHEY_SIMPLEX,
                    0.45, (0, 0, 0), 1)
    for i, strategy in enumerate(results):
        cv2.putText(image, strategy, (left + i * 130, top + height + 62), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    COLOURS[strategy], 2)
    cv2.imwrite(str(path), image)


def main(
    build_dir: Path = DEFAULT_BUILD_DIR,
    budgets: tuple[int, ...] = (10, 20, 40, 80, 160, 320),
    refit_every: int = 10,
    per_visit: int = 10,
    repeats: int = 5,
    held_out: int = 0,
    strategies: tuple[str, ...] = STRATEGIES,
    dense: bool = True,
    dense_top: int = 30,
    dense_random: int = 15,
    dense_trials: int = 2,
    workers: int = 2,
    plot: Path = REPO / "docs" / "label_efficiency.png",
) -> None:
    """Held-out NDCG@10 and top-1 success against labels, for suggested, greedy and random order.

    Args:
        build_dir: the default-model build (scenes' plans and sim results).
        budgets: label counts at which the held-out figures are taken.
        refit_every: the ranker refits after this many labels.
        per_visit: labels given to a scene before the next one is opened.
        repeats: seeds of the scene visiting order (and of the random strategy).
        held_out: the scenes ``i % 3 == held_out`` (in name order) are held out.
        strategies: the label orders compared.
        dense: add the dense pool (:func:`label_dense_pool`) to ``make model``'s labels.
        dense_top, dense_random: the dense pool's heuristic-best and random candidates per scene.
        dense_trials: perturbed floating trials per newly labeled candidate.
        workers: sim worker processes for the dense pool.
        plot: where the PNG goes.
    """
    extra = label_dense_pool(build_dir, dense_top, dense_random, dense_trials, workers) if dense else None
    pools = load_pools(build_dir, extra)
    test = [p for i, p in enumerate(pools) if i % 3 == held_out]
    train = [p for i, p in enumerate(pools) if i % 3 != held_out]
    budget_list = sorted(b for b in budgets if b <= sum(len(p.label) for p in train))
    print(f"cores: {os.cpu_count()}; {len(train)} training scenes ({sum(len(p.label) for p in train)} labeled "
          f"candidates), {len(test)} held-out scenes; refit every {refit_every} labels; {repeats} seeds")
    heuristic = held_out_figures(None, test)
    print(f"heuristic (no labels): NDCG@10 {heuristic[0]:.3f}, top-1 success {heuristic[1]:.3f}")
    runs = {
        strategy: np.asarray([run_strategy(strategy, train, test, budget_list, refit_every, seed, per_visit)
                              for seed in range(repeats)])  # (seeds, budgets, 2)
        for strategy in strategies
    }
    results = {strategy: r.mean(axis=0) for strategy, r in runs.items()}
    print("\n| labels | " + " | ".join(f"{s} NDCG@10 | {s} top-1" for s in strategies) + " |")
    print("|---|" + "---|---|" * len(strategies))
    for b, budget in enumerate(budget_list):
        cells = " | ".join(f"{results[s][b, 0]:.3f} | {results[s][b, 1]:.3f}" for s in strategies)
        print(f"| {budget} | {cells} |")
    print("\npaired difference from random order (same scene visits per seed), mean ± standard error:")
    for strategy in (s for s in strategies if s != "random"):
        diff = runs[strategy] - runs["random"]
        se = diff.std(axis=0, ddof=1) / np.sqrt(max(repeats, 1)) if repeats > 1 else np.zeros_like(diff[0])
        cells = ", ".join(f"{budget}: {diff[:, b, 0].mean():+.3f}±{se[b, 0]:.3f} / {diff[:, b, 1].mean():+.3f}±{se[b, 1]:.3f}"
                          for b, budget in enumerate(budget_list))
        print(f"  {strategy} (NDCG@10 / top-1) {cells}")
    final_random = results["random"][-1]
    for strategy in (s for s in strategies if s != "random"):
        for column, name in ((0, "NDCG@10"), (1, "top-1 success")):
            reached = [budget_list[b] for b in range(len(budget_list)) if results[strategy][b, column] >= final_random[column]]
            when = f"{reached[0]} labels" if reached else "not within the budget"
            print(f"{strategy}: reaches random order's {name} at {budget_list[-1]} labels ({final_random[column]:.3f}) "
                  f"after {when} (ratio {budget_list[-1] / reached[0]:.1f}x)" if reached else
                  f"{strategy}: reaches random order's {name} at {budget_list[-1]} labels: {when}")
    plot.parent.mkdir(parents=True, exist_ok=True)
    draw_plot(results, budget_list, plot)
    print(f"plot: {plot}")


if __name__ == "__main__":
    tyro.cli(main)
