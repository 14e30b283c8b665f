"""The grasp network (torch): a small residual backbone with the ``direct`` or the ``grid`` head.

Seed 002 §3.2 uses ResNet-50 pretrained on ImageNet, a 512-unit fully connected
layer, 0.5 dropout and ReLU, and regresses (x, y, θ, h, w). Here no pretrained
weights can be downloaded and torchvision from PyPI does not load beside this CPU
build of torch, so the backbone is written out: a ResNet-style stack of basic
residual blocks (He et al. 2016: two 3×3 convolutions with batch norm and an
identity or 1×1 projection shortcut) behind ResNet's stem (a strided convolution
and a max pool), eight times narrower than resnet18 and with one block per stage
instead of two. Trained from scratch on a few hundred images on two shared CPU
cores, a ResNet-18/50 would overfit and take hours an epoch; this one has about
0.2 M parameters (under 1 MB), trains in minutes and runs in milliseconds.

Input: (B, 3, S, S) RG-D (:mod:`core.cnn.preprocess`), S a multiple of 16.
Output: ``direct``: (B, 6); ``grid``: (B, 7, S/16, S/16); ``dense``: (B, 5, S/4, S/4)
(:mod:`core.cnn.heads`).

For inference, :func:`inference_copy` folds every batch norm into the convolution before
it and stores the weights channels-last: the same function (to float rounding) in about
60 % of the CPU time of the training network's eval mode (``benchmarks/bench_cnn.py``).
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass

import torch
from torch import nn

from core.cnn.heads import DENSE_OUTPUTS, DENSE_STRIDE, DIRECT_OUTPUTS, GRID_OUTPUTS, HEADS


@dataclass(frozen=True)
class NetworkConfig:
    """The network's shape.

    Attributes:
        head: ``direct`` (one rectangle, the seed's) or ``grid`` (one per cell).
        widths: channels of the stem and of the three residual stages (S/4 after
            the stem's stride-2 convolution and max pool, then S/4, S/8, S/16).
        fc_units: units of the direct head's hidden layer (seed 002: 512).
        dropout: dropout before the direct head's output (seed 002: 0.5).
    """

    head: str = "grid"
    widths: tuple[int, int, int, int] = (16, 24, 48, 64)
    fc_units: int = 512
    dropout: float = 0.5

    def __post_init__(self) -> None:
        if self.head not in HEADS:
            raise ValueError(f"NetworkConfig.head: expected one of {HEADS}, got {self.head!r}")
        widths = tuple(int(w) for w in self.widths)
        if len(widths) != 4 or min(widths) < 1:
            raise ValueError(f"NetworkConfig.widths: expected four positive channel counts, got {self.widths!r}")
        object.__setattr__(self, "widths", widths)
        if self.fc_units < 1:
            raise ValueError(f"NetworkConfig.fc_units: expected >= 1, got {self.fc_units}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"NetworkConfig.dropout: expected [0, 1), got {self.dropout}")

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        data = asdict(self)
        data["widths"] = list(self.widths)
        return data


class ResidualBlock(nn.Module):
    """A basic residual block: conv3×3-BN-ReLU-conv3×3-BN plus the (projected) input, ReLU."""

    def __init__(self, in_channels: int, out_channels: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(out_channels)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(out_channels)
        self.shortcut: nn.Module = nn.Identity()
        if stride != 1 or in_channels != out_channels:
            self.shortcut = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1, stride=stride, bias=False), nn.BatchNorm2d(out_channels)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return torch.relu(y + self.shortcut(x))


class GraspNet(nn.Module):
    """Residual backbone + head (see the module docstring)."""

    def __init__(self, config: NetworkConfig | None = None):
        super().__init__()
        self.config = config or NetworkConfig()
        w0, w1, w2, w3 = self.config.widths
        self.stem = nn.Sequential(
            nn.Conv2d(3, w0, 5, stride=2, padding=2, bias=False), nn.BatchNorm2d(w0), nn.ReLU(inplace=True),
            nn.MaxPool2d(3, stride=2, padding=1),
        )
        self.stages = nn.Sequential(
            ResidualBlock(w0, w1),
            ResidualBlock(w1, w2, stride=2),
            ResidualBlock(w2, w3, stride=2),
            ResidualBlock(w3, w3),
        )
        if self.config.head == "direct":
            self.head: nn.Module = nn.Sequential(
                nn.AdaptiveAvgPool2d(1),
                nn.Flatten(),
                nn.Linear(w3, self.config.fc_units),
                nn.ReLU(inplace=True),
                nn.Dropout(self.config.dropout),
                nn.Linear(self.config.fc_units, DIRECT_OUTPUTS),
            )
        elif self.config.head == "grid":
            self.head = nn.Sequential(
                nn.Conv2d(w3, w3, 3, padding=1), nn.ReLU(inplace=True), nn.Conv2d(w3, GRID_OUTPUTS, 1)
            )
        else:  # dense: two transposed convolutions from S/16 up to S/DENSE_STRIDE
            assert DENSE_STRIDE == 4
            self.head = nn.Sequential(
                nn.ConvTranspose2d(w3, w2, 4, stride=2, padding=1), nn.ReLU(inplace=True),
                nn.ConvTranspose2d(w2, w1, 4, stride=2, padding=1), nn.ReLU(inplace=True),
                nn.Conv2d(w1, w1, 3, padding=1), nn.ReLU(inplace=True), nn.Conv2d(w1, DENSE_OUTPUTS, 1),
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.stages(self.stem(x)))


def parameter_count(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def _fold(conv: nn.Conv2d, bn: nn.Module) -> nn.Conv2d:
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    return fuse_conv_bn_eval(conv, bn) if isinstance(bn, nn.BatchNorm2d) else conv


def _fold_sequential(seq: nn.Sequential) -> nn.Sequential:
    """The sequence with each (Conv2d, BatchNorm2d) pair folded into one convolution."""
    modules, layers = list(seq), []
    i = 0
    while i < len(modules):
        if i + 1 < len(modules) and isinstance(modules[i], nn.Conv2d) and isinstance(modules[i + 1], nn.BatchNorm2d):
            layers.append(_fold(modules[i], modules[i + 1]))
            i += 2
        else:
            layers.append(modules[i])
            i += 1
    return nn.Sequential(*layers)


def inference_copy(net: GraspNet) -> GraspNet:
    """An eval-mode copy of ``net`` for inference: batch norms folded into the convolutions,
    weights channels-last, no gradients. Feed it channels-last inputs
    (``x.contiguous(memory_format=torch.channels_last)``); ``net`` is not changed."""
    fast = copy.deepcopy(net).eval()
    fast.stem = _fold_sequential(fast.stem)
    for block in fast.stages:
        block.conv1, block.bn1 = _fold(block.conv1, block.bn1), nn.Identity()
        block.conv2, block.bn2 = _fold(block.conv2, block.bn2), nn.Identity()
        if isinstance(block.shortcut, nn.Sequential):
            block.shortcut = _fold_sequential(block.shortcut)
    fast = fast.to(memory_format=torch.channels_last)
    for parameter in fast.parameters():
        parameter.requires_grad_(False)
    return fast
