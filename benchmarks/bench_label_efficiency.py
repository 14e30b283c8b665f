"""Label efficiency: held-out NDCG@10 and top-1 success against the number of labels, by label order.

A labeler works through the training scenes in turn, labels ``per_visit`` candidates of each
in a strategy's order (``core.ranking.active``), then opens the next scene:

- *suggested* (what the browser's "After a label: suggested" does): the k-center step of
  :func:`core.ranking.active.diverse_next`, the candidate farthest in standardised feature
  space from the scene's labeled ones (the scene's first: a seeded draw);
- *disagree* (the browser's previous rule), *margin*, *committee* (query by committee:
  ``committee_size`` rankers on bootstrap resamples of the labeled scenes, refitted with the
  ranker), *mixed*, *greedy* (the ranker's best unlabeled) and *random*.

The ranker (NDCGRankSVM, C = 10) refits after every ``refit_every`` labels, as the browser
does in the background; before its first fit the heuristic orders the candidates.

The labels are sim labels on ``make model``'s training scenes (``build/default_model``):
its own labels plus a dense pool, what a labeler sees in the browser's list (the
heuristic's best and a random draw of the other prefilter-OK candidates,
:func:`label_dense_pool`, labeled once and cached), each a success fraction over
perturbed floating trials. A third of the scenes (``i % 3 == held_out`` in name order)
is held out: ``--held-out 1`` is the validation split the orders were chosen on,
``--held-out 0`` the reported one. The figures, taken after every refit, are the held-out
scenes' mean NDCG@10 and the mean success fraction of each held-out scene's top-1 pick.
Printed: the table, each order's paired difference from random order (mean ± standard
error over the seeds, per budget and averaged over the early refits), and the labels each
order needs to reach random order's figure (and 90 % of its gain over the heuristic) at
``target_labels``, with the ratio to random order's count.

Run ``make model`` first. Writes a PNG plot (``--plot``).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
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
COLOURS = {"suggested": (40, 140, 240), "disagree": (200, 60, 160), "margin": (160, 100, 40), "committee": (0, 170, 200),
           "mixed": (0, 110, 200), "greedy": (60, 170, 60), "random": (120, 120, 120)}  # BGR
COMMITTEE_SIZE = 5  # bootstrap rankers of the committee order
COMMITTEE_STREAM = 7  # the committee's bootstrap draws are not the orders' own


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
    strategy: str, train: list[ScenePool], test: list[ScenePool], budget: int, refit_every: int, seed: int,
    per_visit: int, committee_size: int = COMMITTEE_SIZE,
) -> np.ndarray:
    """One labeler's session: (budget // refit_every, 2) held-out NDCG@10 and top-1 after each refit."""
    rng = np.random.default_rng([seed, zlib.crc32(strategy.encode())])
    committee_rng = np.random.default_rng([seed, COMMITTEE_STREAM])
    order = [train[i] for i in np.random.default_rng(seed).permutation(len(train))]  # same visits for every strategy
    labeled = {pool.name: np.zeros(len(pool.label), dtype=bool) for pool in train}
    model: NDCGRankSVM | None = None
    committee: list[NDCGRankSVM] = []
    figures, n, visit = [], 0, 0
    while n < budget and visit < len(order) * max(len(p.label) for p in train):
        pool = order[visit % len(order)]
        visit += 1
        for _ in range(per_visit):  # a labeler labels a few candidates of a scene, then opens the next
            scores = pool.heuristic if model is None else model.decision_function(pool.X)
            pick = next_by_strategy(strategy, scores, labeled[pool.name], rng=rng, reference=pool.heuristic,
                                    features=pool.X, seed=zlib.crc32(f"{seed}/{pool.name}".encode()),
                                    committee=[m.decision_function(pool.X) for m in committee])
            if pick is None or n >= budget:
                break
            labeled[pool.name][pick] = True
            n += 1
            if n % refit_every == 0:
                model = refit(train, labeled) or model
                if strategy == "committee" and model is not None:
                    committee = fit_committee(train, labeled, committee_size, committee_rng)
                figures.append(held_out_figures(model, test))
    return np.asarray(figures)


def fit_committee(
    train: list[ScenePool], labeled: dict[str, np.ndarray], size: int, rng: np.random.Generator,
) -> list[NDCGRankSVM]:
    """Rankers fitted on ``size`` bootstrap resamples of the labeled scenes (those a resample
    leaves without two different labels in one scene are skipped)."""
    scenes = [pool for pool in train if labeled[pool.name].sum() >= 2]
    members = []
    for _ in range(size):
        drawn = [scenes[i] for i in rng.integers(0, len(scenes), len(scenes))]
        ys = [pool.label[labeled[pool.name]] for pool in drawn]
        if not any(np.unique(y).size > 1 for y in ys):
            continue
        X = np.concatenate([pool.X[labeled[pool.name]] for pool in drawn])
        groups = np.concatenate([np.full(len(y), j) for j, y in enumerate(ys)])
        members.append(NDCGRankSVM(C=10.0).fit(X, np.concatenate(ys), groups))
    return members


def _run(args: tuple) -> np.ndarray:
    return run_strategy(*args)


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


def draw_plot(results: dict[str, np.ndarray], grid: list[int], heuristic: tuple[float, float], title: str,
              path: Path) -> None:
    """Two panels (NDCG@10, top-1) of the mean curves over ``grid`` (log scale), the heuristic dashed."""
    import cv2

    width, height, left, top, gap = 420, 260, 60, 58, 40
    image = np.full((top + height + 70, 2 * (left + width) + gap + 30, 3), 255, np.uint8)
    cv2.putText(image, title, (left, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    xs = np.log2(np.asarray(grid, dtype=float))
    for panel, (name, column) in enumerate((("held-out NDCG@10", 0), ("held-out top-1 success", 1))):
        x0 = panel * (left + width + gap) + left
        cv2.putText(image, name, (x0, 44), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
        values = np.concatenate([r[:, column] for r in results.values()] + [[heuristic[column]]])
        lo, hi = float(values.min()) - 0.02, float(values.max()) + 0.02

        def y_of(v: np.ndarray | float, lo: float = lo, hi: float = hi) -> np.ndarray:
            return np.asarray(top + height - (np.asarray(v) - lo) / (hi - lo) * height)

        cv2.rectangle(image, (x0, top), (x0 + width, top + height), (0, 0, 0), 1)
        for tick in np.linspace(lo, hi, 5):
            cv2.putText(image, f"{tick:.2f}", (x0 - 52, int(y_of(tick)) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                        (80, 80, 80), 1)
        px = x0 + (xs - xs[0]) / (xs[-1] - xs[0]) * width
        for b in (b for b in (10, 20, 40, 80, 160, 320, 640) if b in grid):
            x = int(px[grid.index(b)])
            cv2.putText(image, str(b), (x - 10, top + height + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1)
        y_h = int(y_of(heuristic[column]))
        for x in range(x0, x0 + width, 12):
            cv2.line(image, (x, y_h), (min(x + 6, x0 + width), y_h), (0, 0, 0), 1)
        for strategy, r in results.items():
            points = np.stack([px, y_of(r[:, column])], axis=1).astype(np.int32)
            cv2.polylines(image, [points], False, COLOURS.get(strategy, (0, 0, 0)), 2)
        cv2.putText(image, "labels (log scale)", (x0 + width // 2 - 60, top + height + 40), cv2.FONT_HERSHEY_SIMPLEX,
                    0.45, (0, 0, 0), 1)
    for i, strategy in enumerate([*results, "heuristic (dashed)"]):
        cv2.putText(image, strategy, (left + i * 125, top + height + 62), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    COLOURS.get(strategy, (0, 0, 0)), 2)
    cv2.imwrite(str(path), image)


def labels_to_reach(curve: np.ndarray, grid: list[int], target: float, stay: bool = False) -> int | None:
    """The first label count of ``grid`` at which the mean ``curve`` is at least ``target`` (with
    ``stay``: from which it stays at least ``target`` to the end of the grid)."""
    above = curve >= target
    if stay:
        below = np.flatnonzero(~above)
        first = 0 if below.size == 0 else int(below[-1]) + 1
        return grid[first] if first < len(grid) else None
    reached = np.flatnonzero(above)
    return grid[int(reached[0])] if reached.size else None


def _count(count: int | None, base: int | None, last: int) -> str:
    ratio = f"{base / count:.2f}x" if count and base else "-"
    return f"{count if count else f'not by {last}':>10} ({ratio})"


def print_labels_to_target(results: dict[str, np.ndarray], grid: list[int], heuristic: tuple[float, float],
                           target_labels: int) -> None:
    """For each order, the labels its mean curve needs to reach (a) random order's figure at
    ``target_labels`` and (b) 90 % of random order's gain over the heuristic at ``target_labels``,
    and the ratio of random order's count to it."""
    at = grid.index(target_labels)
    for column, name in ((0, "NDCG@10"), (1, "top-1 success")):
        reach = results["random"][at, column]
        targets = (("random's figure at", reach),
                   ("90 % of random's gain at", heuristic[column] + 0.9 * (reach - heuristic[column])))
        for words, target in targets:
            print(f"\nlabels to reach {words} {target_labels} labels, {name} {target:.3f}: the first label count of "
                  f"the mean curve, and the one from which it stays there to {grid[-1]} (ratio: random's / the order's):")
            first = labels_to_reach(results["random"][:, column], grid, target)
            stays = labels_to_reach(results["random"][:, column], grid, target, stay=True)
            for strategy, curve in results.items():
                print(f"  {strategy:10s} first {_count(labels_to_reach(curve[:, column], grid, target), first, grid[-1])}"
                      f"   stays {_count(labels_to_reach(curve[:, column], grid, target, stay=True), stays, grid[-1])}")


def main(
    build_dir: Path = DEFAULT_BUILD_DIR,
    budgets: tuple[int, ...] = (10, 20, 40, 80, 160, 320),
    refit_every: int = 10,
    per_visit: int = 10,
    repeats: int = 10,
    held_out: int = 0,
    strategies: tuple[str, ...] = ("suggested", "disagree", "greedy", "random"),
    target_labels: int = 160,
    early_labels: int = 80,
    committee_size: int = COMMITTEE_SIZE,
    processes: int = 2,
    dense: bool = True,
    dense_top: int = 30,
    dense_random: int = 15,
    dense_trials: int = 2,
    workers: int = 2,
    plot: Path | None = None,
    curves: Path | None = None,
) -> None:
    """Held-out NDCG@10 and top-1 success against labels, for each label order and random order.

    Args:
        build_dir: the default-model build (scenes' plans and sim results).
        budgets: label counts shown in the table (figures are taken after every refit).
        refit_every: the ranker refits after this many labels.
        per_visit: labels given to a scene before the next one is opened.
        repeats: seeds of the scene visiting order (and of the orders' draws).
        held_out: the scenes ``i % 3 == held_out`` (in name order) are held out; 0 is the reported
            split, 1 the validation split the orders were chosen on.
        strategies: the label orders compared (``core.ranking.active.STRATEGIES``; random is always run).
        target_labels: the labels-to-target figures aim at random order's figures at this count.
        early_labels: the paired mean difference is also given over the refits up to this count.
        committee_size: bootstrap rankers of the committee order.
        processes: worker processes for the labeling sessions (at most 2 on the shared machine).
        dense: add the dense pool (:func:`label_dense_pool`) to ``make model``'s labels.
        dense_top, dense_random: the dense pool's heuristic-best and random candidates per scene.
        dense_trials: perturbed floating trials per newly labeled candidate.
        workers: sim worker processes for the dense pool.
        plot: where the PNG goes; default docs/label_efficiency.png (held_out 0) or
            docs/label_efficiency_validation.png.
        curves: if given, a JSON file of every seed's figures after every refit.
    """
    unknown = [s for s in strategies if s not in STRATEGIES]
    if unknown:
        raise SystemExit(f"--strategies: unknown {unknown}; expected some of {STRATEGIES}")
    strategies = (*[s for s in strategies if s != "random"], "random")
    extra = label_dense_pool(build_dir, dense_top, dense_random, dense_trials, workers) if dense else None
    pools = load_pools(build_dir, extra)
    test = [p for i, p in enumerate(pools) if i % 3 == held_out]
    train = [p for i, p in enumerate(pools) if i % 3 != held_out]
    budget = min(max(budgets), sum(len(p.label) for p in train)) // refit_every * refit_every
    grid = list(range(refit_every, budget + 1, refit_every))
    shown = [b for b in budgets if b in grid]
    print(f"cores: {os.cpu_count()}; held-out scenes i % 3 == {held_out} "
          f"({'reported' if held_out == 0 else 'validation'} split); {len(train)} training scenes "
          f"({sum(len(p.label) for p in train)} labeled candidates), {len(test)} held-out scenes; "
          f"{per_visit} labels per scene visit, refit every {refit_every} labels; {repeats} seeds")
    heuristic = held_out_figures(None, test)
    print(f"heuristic (no labels): NDCG@10 {heuristic[0]:.3f}, top-1 success {heuristic[1]:.3f}")
    jobs = [(s, train, test, budget, refit_every, seed, per_visit, committee_size) for s in strategies
            for seed in range(repeats)]
    start = time.perf_counter()
    from tqdm import tqdm

    progress = {"desc": "labeling sessions", "total": len(jobs), "file": sys.stderr}
    if processes > 1:
        with multiprocessing.Pool(min(processes, 2)) as workers_pool:
            sessions = list(tqdm(workers_pool.imap(_run, jobs, chunksize=1), **progress))
    else:
        sessions = [_run(job) for job in tqdm(jobs, **progress)]
    print(f"{len(jobs)} labeling sessions in {time.perf_counter() - start:.0f} s wall")
    runs = {s: np.stack(sessions[i * repeats:(i + 1) * repeats]) for i, s in enumerate(strategies)}  # (seeds, grid, 2)
    results = {s: r.mean(axis=0) for s, r in runs.items()}
    if curves is not None:
        curves.write_text(json.dumps({"held_out": held_out, "labels": grid, "heuristic": heuristic,
                                      "runs": {s: r.tolist() for s, r in runs.items()}}))
    print("\n| labels | " + " | ".join(f"{s} NDCG@10 | {s} top-1" for s in strategies) + " |")
    print("|---|" + "---|---|" * len(strategies))
    for b in shown:
        cells = " | ".join(f"{results[s][grid.index(b), 0]:.3f} | {results[s][grid.index(b), 1]:.3f}"
                           for s in strategies)
        print(f"| {b} | {cells} |")
    early = [i for i, b in enumerate(grid) if b <= early_labels]
    print(f"\npaired difference from random order (same scene visits per seed), NDCG@10 / top-1, mean ± standard "
          f"error over {repeats} seeds; 'mean <= {early_labels}' averages each seed's difference over the refits "
          f"at {grid[0]}..{grid[early[-1]]} labels:")
    print("\n| order | " + " | ".join(str(b) for b in shown) + f" | mean <= {early_labels} |")
    print("|---|" + "---|" * (len(shown) + 1))
    for strategy in strategies[:-1]:
        diff = runs[strategy] - runs["random"]
        diffs = [diff[:, grid.index(b)] for b in shown] + [diff[:, early].mean(axis=1)]  # each (seeds, 2)
        cells = " | ".join(" / ".join(f"{d[:, c].mean():+.3f} ± {d[:, c].std(ddof=1) / np.sqrt(repeats):.3f}"
                                      if repeats > 1 else f"{d[:, c].mean():+.3f}" for c in (0, 1)) for d in diffs)
        print(f"| {strategy} | {cells} |")
    if target_labels in grid:
        print_labels_to_target(results, grid, heuristic, target_labels)
    path = plot or REPO / "docs" / ("label_efficiency.png" if held_out == 0 else "label_efficiency_validation.png")
    path.parent.mkdir(parents=True, exist_ok=True)
    split = "reported split (held-out i % 3 == 0)" if held_out == 0 else f"validation split (held-out i % 3 == {held_out})"
    draw_plot(results, grid, heuristic, f"{split}, {repeats} seeds, mean of each order", path)
    print(f"\nplot: {path}")


if __name__ == "__main__":
    tyro.cli(main)
