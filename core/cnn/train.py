"""Training the grasp network on a :class:`~core.cnn.dataset.RectangleDataset` (CPU, deterministic).

Each epoch visits the ``train`` split in a seeded order, in mini-batches; every
image is augmented anew (:func:`core.cnn.preprocess.augment`: any rotation, a shift
and a mirror, moving its rectangles alike) from ``default_rng([seed, epoch])``.

Losses (smooth L1 on the encoded parameters of :mod:`core.cnn.heads`):

- ``direct``: the distance to the *nearest* positive rectangle of the image
  (min over the image's positives, as multi-label regression needs: the mean of
  several good grasps is often a bad one); images without a positive are skipped;
- ``grid``: a binary cross-entropy on every cell's graspability (1 where a
  positive's centre falls, else 0; ``pos_weight`` balances the few positive cells),
  plus, in each positive cell, the distance to the nearest positive centred there.

Determinism: ``torch.manual_seed``, ``torch.use_deterministic_algorithms(True)``,
and a fixed thread count (``TrainConfig.threads``): the same data, config, thread
count and machine give the same weights.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
import torch.nn.functional as F

from core.cnn.dataset import RectangleDataset
from core.cnn.heads import cell_of, encode_params
from core.cnn.inference import predict, set_torch_threads, top1_accuracy
from core.cnn.model_io import LoadedModel, save_model
from core.cnn.network import GraspNet, NetworkConfig, parameter_count
from core.cnn.preprocess import augment
from core.cnn.rectangles import Rectangles


@dataclass(frozen=True)
class TrainConfig:
    """One training run.

    Attributes:
        network: the network's shape and head.
        epochs: passes over the training split.
        batch_size: images per step.
        learning_rate: Adam's initial rate (cosine decay to 0 over the run).
        weight_decay: L2 penalty.
        seed: seeds the weights, the order and the augmentation.
        augment: rotate, shift and mirror the training images.
        pos_weight: the grid head's weight of a positive cell in the cross-entropy.
        checkpoint_every: write a checkpoint every this many epochs (0 = never).
        threads: torch CPU threads (0 = ``os.cpu_count()``); part of the determinism
            contract: the same thread count gives the same weights.
    """

    network: NetworkConfig = field(default_factory=NetworkConfig)
    epochs: int = 60
    batch_size: int = 16
    learning_rate: float = 2e-3
    weight_decay: float = 1e-4
    seed: int = 0
    augment: bool = True
    pos_weight: float = 4.0
    checkpoint_every: int = 10
    threads: int = 0

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrainConfig.{name}: expected at least 1, got {getattr(self, name)}")
        for name in ("learning_rate", "pos_weight"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TrainConfig.{name}: expected > 0, got {getattr(self, name)}")
        for name in ("weight_decay", "checkpoint_every", "threads"):
            if getattr(self, name) < 0:
                raise ValueError(f"TrainConfig.{name}: expected >= 0, got {getattr(self, name)}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        data = asdict(self)
        data["network"] = self.network.to_dict()
        return data


def make_deterministic(seed: int, threads: int = 0) -> int:
    """Seed torch, force deterministic kernels, fix the thread count (0 = all cores); returns it."""
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    return set_torch_threads(threads)


def _min_per_group(losses: torch.Tensor, groups: torch.Tensor) -> torch.Tensor:
    """Sum over groups of the smallest loss in each group ((P,) losses, (P,) group ids)."""
    same = groups[:, None] == groups[None, :]
    smallest = torch.where(same, losses[None, :], torch.full_like(same, float("inf"), dtype=losses.dtype)).amin(1)
    members = same.sum(1).to(losses.dtype)
    return (smallest / members).sum()


def _batch_targets(
    positives: list[Rectangles], size: int, grid: int
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """(P,) image ids, (P,) cells, (P, 6) encoded params, (P, 2) in-cell offsets of a batch's positives."""
    images, cells, params, offsets = [], [], [], []
    for b, rects in enumerate(positives):
        if not len(rects):
            continue
        c = cell_of(rects, size, grid)
        keep = c >= 0
        rects, c = rects.subset(keep), c[keep]
        images.append(np.full(len(rects), b))
        cells.append(c)
        params.append(encode_params(rects, size))
        offsets.append((rects.centre / (size / grid) - np.floor(rects.centre / (size / grid))).astype(np.float32))
    if not images:
        return np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros((0, 6), np.float32), np.zeros((0, 2), np.float32)
    return np.concatenate(images), np.concatenate(cells), np.concatenate(params), np.concatenate(offsets)


def batch_loss(
    output: torch.Tensor, positives: list[Rectangles], head: str, size: int, pos_weight: float
) -> torch.Tensor:
    """The loss of one batch (see the module docstring); ``positives`` in input px."""
    if head == "dense":
        return _dense_loss(output, positives, size, pos_weight)
    grid = output.shape[-1] if head == "grid" else 1
    images, cells, params, offsets = _batch_targets(positives, size, grid)
    images_t = torch.from_numpy(images)
    params_t = torch.from_numpy(params)
    if head == "direct":
        if len(images) == 0:
            return output.sum() * 0.0
        per_gt = F.smooth_l1_loss(output[images_t], params_t, reduction="none", beta=0.1).sum(1)
        return _min_per_group(per_gt, images_t) / len(np.unique(images))
    B = output.shape[0]
    logits = output[:, 0].reshape(B, -1)
    target = torch.zeros_like(logits)
    cells_t = torch.from_numpy(cells)
    if len(images):
        target[images_t, cells_t] = 1.0
    confidence = F.binary_cross_entropy_with_logits(
        logits, target, pos_weight=torch.tensor(pos_weight, dtype=logits.dtype)
    )
    if len(images) == 0:
        return confidence
    flat = output.reshape(B, output.shape[1], -1)[images_t, :, cells_t]  # (P, 7)
    predicted = torch.cat([torch.sigmoid(flat[:, 1:3]), flat[:, 3:]], dim=1)
    wanted = torch.cat([torch.from_numpy(offsets), params_t[:, 2:]], dim=1)
    per_gt = F.smooth_l1_loss(predicted, wanted, reduction="none", beta=0.1).sum(1)
    groups = images_t * (grid * grid) + cells_t
    n_cells = len(np.unique(images * grid * grid + cells))
    return confidence + _min_per_group(per_gt, groups) / n_cells


def _dense_loss(output: torch.Tensor, positives: list[Rectangles], size: int, pos_weight: float) -> torch.Tensor:
    """GG-CNN's loss: cross-entropy of the quality map on the positives' centre thirds, and
    smooth-L1 of the angle and size maps where they are marked."""
    from core.cnn.heads import dense_targets

    masks, maps = zip(*(dense_targets(rects, size) for rects in positives))
    mask = torch.from_numpy(np.stack(masks))  # (B, M, M)
    wanted = torch.from_numpy(np.stack(maps))  # (B, 4, M, M)
    confidence = F.binary_cross_entropy_with_logits(
        output[:, 0], mask, pos_weight=torch.tensor(pos_weight, dtype=output.dtype)
    )
    marked = mask.bool()
    if not bool(marked.any()):
        return confidence
    predicted = output[:, 1:].permute(0, 2, 3, 1)[marked]  # (P, 4)
    target = wanted.permute(0, 2, 3, 1)[marked]
    return confidence + F.smooth_l1_loss(predicted, target, beta=0.1, reduction="none").sum(1).mean()


def evaluate_split(model: LoadedModel, data: RectangleDataset, split: str) -> dict[str, Any]:
    """Top-1 rectangle-metric accuracy on one split's images with a positive: images, correct, accuracy."""
    idx = np.array([i for i in data.indices(split) if len(data.positives[i])], dtype=np.intp)
    if len(idx) == 0:
        return {"images": 0, "correct": 0, "accuracy": None}
    predictions = [rects for rects, _ in predict(model, data.inputs[idx])]
    accuracy = top1_accuracy(predictions, [data.positives[i] for i in idx])
    return {"images": len(idx), "correct": round(accuracy * len(idx)), "accuracy": round(accuracy, 4)}


def train(
    data: RectangleDataset, config: TrainConfig, out: str | os.PathLike[str] | None = None,
    checkpoint_dir: str | os.PathLike[str] | None = None, progress: bool = True,
) -> tuple[LoadedModel, dict[str, Any]]:
    """Train a network on ``data``'s train split; optionally write the model and checkpoints.

    Returns:
        The trained model (eval mode) and a JSON-ready report: loss per epoch, the
        rectangle metric per split, parameter count, seconds, threads.
    """
    from tqdm import tqdm

    threads = make_deterministic(config.seed, config.threads)
    net = GraspNet(config.network)
    train_idx = data.indices("train")
    if len(train_idx) == 0:
        raise ValueError(f"{data.folder}: split 'train': no images to train on")
    size = data.config.input_size
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    steps_per_epoch = -(-len(train_idx) // config.batch_size)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=config.epochs * steps_per_epoch)
    losses: list[float] = []
    started = time.perf_counter()
    bar = tqdm(range(config.epochs), desc=f"cnn train {config.network.head}", unit="epoch",
               file=sys.stderr, disable=not progress)
    for epoch in bar:
        rng = np.random.default_rng([config.seed, epoch])
        order = train_idx[rng.permutation(len(train_idx))]
        net.train()
        total = 0.0
        for start in range(0, len(order), config.batch_size):
            batch = order[start : start + config.batch_size]
            images, positives = [], []
            for i in batch:
                if config.augment:
                    image, (rects,) = augment(data.inputs[i], [data.positives[i]], rng)
                else:
                    image, rects = data.inputs[i], data.positives[i]
                images.append(image)
                positives.append(rects)
            output = net(torch.from_numpy(np.stack(images)))
            loss = batch_loss(output, positives, config.network.head, size, config.pos_weight)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            scheduler.step()
            total += float(loss.detach()) * len(batch)
        losses.append(total / len(order))
        bar.set_postfix(loss=f"{losses[-1]:.4f}")
        if checkpoint_dir is not None and config.checkpoint_every and (epoch + 1) % config.checkpoint_every == 0:
            save_model(Path(checkpoint_dir) / f"epoch_{epoch + 1:03d}.pt", net, data.config,
                       train={**config.to_dict(), "epoch": epoch + 1})
    net.eval()
    model = LoadedModel(net, data.config, str(out or ""), config.to_dict())
    report = {
        "head": config.network.head,
        "parameters": parameter_count(net),
        "epochs": config.epochs,
        "loss": [round(v, 5) for v in losses],
        "seconds": round(time.perf_counter() - started, 1),
        "threads": threads,
        "data": {"folder": data.folder, "splits": data.counts()},
        "rectangle_metric": {split: evaluate_split(model, data, split) for split in ("train", "test_image", "test_object")},
    }
    model.metrics = {"rectangle_metric": report["rectangle_metric"], "data": report["data"]}
    if out is not None:
        save_model(out, net, data.config, train=config.to_dict(), metrics=model.metrics)
    return model, report
