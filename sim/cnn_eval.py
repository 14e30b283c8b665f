"""The CNN judged in sim (issue 16 §3): each planner's top-1 grasp on the same scenes, on two hands.

For each round ``r`` a scene of the run's kind is generated from ``(seed, r)`` (a seed
other than the training data's 0 by default, so no training scene comes back). Every
planner plans on it; its top-1 grasp (prefilter-OK candidates first, then its own
score: the CNN's graspability, the edge-pair heuristic, the centre-point quality) is
executed floating on

- the two-finger Panda hand (``sim.execute.execute_grasp``), and
- the project's underactuated three-finger hand (``sim.execute_kinds``), at the same
  pose: the rectangle's centre and closing axis, approach straight down,

each under the round's seeded pose and friction perturbation (``sim.perturb``,
the same for every planner). A trial succeeds when the hand lifts an object and holds
it. The figure per planner and hand is successes / rounds (a round without a grasp is
a failure), seed 002's "stable grasps" rate (its anchor: 80 % over 6 objects x 20 trials).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.perturb import PerturbationConfig

HANDS = ("two_finger", "three_finger")
DEFAULT_PLANNERS = ("cnn", "edge_pairs", "centre_point")


@dataclass(frozen=True)
class CnnSimConfig:
    """One sim comparison.

    Attributes:
        kind: scene kind (``single`` | ``packed`` | ``pile``).
        rounds: scenes.
        seed: base seed of the scenes and perturbations (the training data uses 0).
        planners: registry names compared on the same scenes.
        hands: gripper kinds each top-1 grasp runs on.
        perturbation: pose and friction noise of each trial.
    """

    kind: str = "single"
    rounds: int = 20
    seed: int = 1
    planners: tuple[str, ...] = DEFAULT_PLANNERS
    hands: tuple[str, ...] = HANDS
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)

    def __post_init__(self) -> None:
        if self.kind not in ("single", "packed", "pile"):
            raise ValueError(f"CnnSimConfig.kind: expected single, packed or pile, got {self.kind!r}")
        if self.rounds < 1:
            raise ValueError(f"CnnSimConfig.rounds: expected at least 1, got {self.rounds}")
        unknown = [h for h in self.hands if h not in HANDS]
        if unknown or not self.hands:
            raise ValueError(f"CnnSimConfig.hands: expected some of {HANDS}, got {self.hands!r}")


def top1(grasps: Any) -> int | None:
    """Index of a GraspSet's top-1 grasp: prefilter-OK first, then by score; None if empty."""
    from core.grasps import Prefilter

    if not len(grasps):
        return None
    order = grasps.order()
    ok = grasps.prefilter[order] == Prefilter.OK
    return int(np.concatenate([order[ok], order[~ok]])[0])


def run_round(config: CnnSimConfig, index: int, planners: dict[str, Any]) -> list[dict[str, Any]]:
    """Every planner's top-1 on scene ``index``, run on every hand; one row per (planner, hand)."""
    from sim.execute_kinds import execute_candidate
    from sim.perturb import sample_perturbation
    from sim.scenegen import SceneGenConfig, generate_scene
    from sim.world import build_world

    scene = generate_scene(SceneGenConfig(kind=config.kind), seed=config.seed, index=index)
    perturbation = sample_perturbation(np.random.default_rng([config.seed, index, 7]), config.perturbation)
    rows = []
    with build_world(scene) as world:
        for name, planner in planners.items():
            grasps = planner.plan(scene, seed=config.seed)
            best = top1(grasps)
            for hand in config.hands:
                row = {"round": index, "scene": scene.name, "planner": name, "hand": hand,
                       "key": None, "reason": "no grasp", "success": False}
                if best is not None:
                    T = perturbation.apply(grasps.T_world_grasp[best])
                    outcome = execute_candidate(world, hand, T, float(grasps.width[best]), mode="floating",
                                                seed=config.seed, friction_scale=perturbation.friction_scale)
                    row.update(key=str(grasps.keys[best]), reason=outcome.reason,
                               success=outcome.reason == "success")
                rows.append(row)
    return rows


def compare_in_sim(config: CnnSimConfig, progress: bool = True) -> dict[str, Any]:
    """Run every round (in this process); a JSON-ready report: success rate per planner and hand, the rows."""
    from tqdm import tqdm

    from core.planners import get_planner
    from sim.bullet import stdout_to_stderr

    planners = {name: get_planner(name) for name in config.planners}
    rows: list[dict[str, Any]] = []
    with stdout_to_stderr():
        for index in tqdm(range(config.rounds), desc=f"cnn sim {config.kind}", unit="scene", file=sys.stderr,
                          disable=not progress):
            rows += run_round(config, index, planners)
    table: dict[str, dict[str, Any]] = {}
    for name in config.planners:
        table[name] = {}
        for hand in config.hands:
            hits = [r["success"] for r in rows if r["planner"] == name and r["hand"] == hand]
            table[name][hand] = {"successes": int(sum(hits)), "rounds": len(hits),
                                 "rate": round(float(np.mean(hits)), 4) if hits else None}
    return {"kind": config.kind, "rounds": config.rounds, "seed": config.seed, "success": table, "rows": rows}
