"""Running a trained network: rectangles with a quality, best first, and the rectangle metric.

``torch`` is imported here and in the modules next to it only; the planner imports
this module lazily, so commands that do not plan with the CNN never load torch.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import torch

from core.cnn.heads import decode_dense, decode_grid, decode_params
from core.cnn.model_io import LoadedModel
from core.cnn.rectangles import Rectangles, rectangle_matches


def set_torch_threads(threads: int = 0) -> int:
    """Set torch's CPU thread count (0 = every core, ``os.cpu_count()``); returns it."""
    threads = threads if threads > 0 else max(1, os.cpu_count() or 1)
    torch.set_num_threads(threads)
    return threads


def predict(model: LoadedModel, inputs: npt.NDArray[np.float32], batch_size: int = 32) -> list[tuple[Rectangles, npt.NDArray[np.float64]]]:
    """Rectangles (input px) and quality per input, best first.

    Args:
        model: the loaded network.
        inputs: (B, 3, S, S) RG-D inputs.
        batch_size: inputs per forward pass.

    Returns:
        Per input: the rectangles (the direct head: one; the grid head: one per cell; the
        dense head: one per quality peak)
        and their (n,) quality in [0, 1] (graspability; 1 for the direct head), sorted
        by descending quality.
    """
    size = inputs.shape[-1]
    results: list[tuple[Rectangles, npt.NDArray[np.float64]]] = []
    net = model.inference_net()  # batch norm folded, channels-last (made once per model)
    with torch.inference_mode():
        for start in range(0, len(inputs), batch_size):
            batch = torch.from_numpy(np.ascontiguousarray(inputs[start : start + batch_size]))
            out = net(batch.contiguous(memory_format=torch.channels_last)).numpy()
            for row in out:
                if model.head == "direct":
                    results.append((decode_params(row[None], size), np.ones(1)))
                    continue
                rects, quality = decode_dense(row, size) if model.head == "dense" else decode_grid(row, size)
                order = np.argsort(-quality, kind="stable")
                results.append((rects.subset(order), quality[order]))
    return results


def top1_accuracy(predictions: Sequence[Rectangles], positives: Sequence[Rectangles]) -> float:
    """Share of images whose first predicted rectangle is correct by the rectangle metric."""
    if not predictions:
        return float("nan")
    hits = [bool(rectangle_matches(p.subset([0]), t)[0]) if len(p) else False for p, t in zip(predictions, positives)]
    return float(np.mean(hits))
