"""Benchmark of the CNN grasp-rectangle planner's CPU inference (issue 16 §2: ≤ 100 ms per image).

In one run, on a shipped 640 × 480 scene (``single_000``) and the shipped model
(``models/cnn_grid.pt``; an untrained network of the same shape if it is missing):

1. the network's forward pass on one RG-D input (torch, one thread: the planner's setting):
   the inference copy the planner runs (``network.inference_copy``: batch norm folded,
   channels-last) beside the training network in eval mode, the baseline; then the
   inference copy on every core;
2. the whole planner per image (``get_planner("cnn").plan``: RG-D input, forward,
   decoding, rectangles to grasps);
3. the naive baseline, side by side: the same forward pass in plain numpy
   (``core.cnn.reference``, a sum over kernel taps), which must give the same output;
4. the project's planner on the same scene for scale: edge pairs (seed 001), run once.

Each figure is the wall time (median and minimum of ``--repeats`` runs) and the CPU time
of this process per run (``time.process_time``, median). Prints JSON with the figures,
their ratios and ``os.cpu_count()``. On a machine shared with other jobs the wall-clock
medians are upper bounds; CPU time is what one run costs whatever the load.

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_cnn.py [--repeats 20]`` (about 30 s).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np

TARGET_S = 0.1  # issue 16: CPU inference per image
REPO = Path(__file__).resolve().parents[1]


def _timed(fn, repeats: int) -> tuple[list[float], list[float]]:
    """(wall s, CPU s of this process) of each of ``repeats`` calls."""
    wall, cpu = [], []
    for _ in range(repeats):
        started, started_cpu = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - started_cpu)
        wall.append(time.perf_counter() - started)
    return wall, cpu


def _ms(timing: tuple[list[float], list[float]]) -> dict[str, float | int]:
    wall, cpu = timing
    return {"median": round(1000 * statistics.median(wall), 2), "min": round(1000 * min(wall), 2),
            "cpu_median": round(1000 * statistics.median(cpu), 2), "runs": len(wall)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--scene", default="single_000")
    args = parser.parse_args()

    import torch

    from core.cnn.inference import set_torch_threads
    from core.cnn.model_io import load_model
    from core.cnn.network import GraspNet, inference_copy
    from core.cnn.planner import DEFAULT_MODEL
    from core.cnn.preprocess import InputConfig, rgd_input
    from core.cnn.reference import reference_forward
    from core.planners import get_planner
    from core.scene_io import load_any

    scene = load_any(args.scene)
    if DEFAULT_MODEL.is_file():
        model = load_model(DEFAULT_MODEL)
        net, input_config, model_name = model.net, model.input, str(DEFAULT_MODEL.relative_to(REPO))
    else:
        torch.manual_seed(0)
        net, input_config, model_name = GraspNet().eval(), InputConfig(), "untrained (models/cnn_grid.pt missing)"
    x, _ = rgd_input(scene.rgb, scene.depth, input_config)
    batch = torch.from_numpy(x[None])
    batch_cl = batch.contiguous(memory_format=torch.channels_last)
    folded = inference_copy(net)

    def forward_plain() -> np.ndarray:
        with torch.inference_mode():
            return net(batch).numpy()[0]

    def forward() -> np.ndarray:
        with torch.inference_mode():
            return folded(batch_cl).numpy()[0]

    all_cores = set_torch_threads(0)
    forward()  # warm-up
    forward_all = _timed(forward, args.repeats)
    set_torch_threads(1)
    forward_plain()
    forward()
    plain = _timed(forward_plain, args.repeats)
    fast_t = _timed(forward, args.repeats)

    planner = get_planner("cnn", model=DEFAULT_MODEL) if DEFAULT_MODEL.is_file() else None
    plan_t: tuple[list[float], list[float]] | None = None
    if planner is not None:
        planner.plan(scene)  # loads the model once
        plan_t = _timed(lambda: planner.plan(scene), args.repeats)

    state = {k: v.numpy() for k, v in net.state_dict().items()}
    naive_repeats = max(1, args.repeats // 5)
    naive_t = _timed(lambda: reference_forward(state, net.config, x), naive_repeats)
    agree = bool(np.allclose(reference_forward(state, net.config, x), forward(), rtol=1e-3, atol=1e-3))
    folded_agrees = bool(np.allclose(forward_plain(), forward(), rtol=1e-4, atol=1e-4))

    edge_s, _ = _timed(lambda: get_planner("edge_pairs").plan(scene), 1)

    fast = statistics.median(fast_t[1])  # CPU: the load does not inflate it
    naive = statistics.median(naive_t[1])
    plan_median = statistics.median(plan_t[0]) if plan_t else None
    report = {
        "cpu_count": os.cpu_count(),
        "torch": torch.__version__,
        "scene": scene.name,
        "model": model_name,
        "input": [3, input_config.input_size, input_config.input_size],
        "load_average": os.getloadavg()[0],
        "forward_ms_1_thread": _ms(fast_t),
        "forward_ms_1_thread_unfolded_baseline": _ms(plain) | {"same_output": folded_agrees},
        "speedup_folded_vs_unfolded_cpu": round(statistics.median(plain[1]) / fast, 2),
        f"forward_ms_{all_cores}_threads": _ms(forward_all),
        "planner_ms": _ms(plan_t) if plan_t else None,
        "target_ms": 1000 * TARGET_S,
        "within_target_wall_median": (plan_median if plan_median is not None else fast) <= TARGET_S,
        "naive_numpy_forward_ms": _ms(naive_t) | {"same_output": agree},
        "speedup_vs_naive_cpu": round(naive / fast, 1),  # 1-thread torch vs the naive numpy forward
        "edge_pairs_plan_ms": round(1000 * edge_s[0], 1),
        "speedup_planner_vs_edge_pairs": round(edge_s[0] / plan_median, 1) if plan_median else None,
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
