"""Saving and loading a trained grasp network (``models/cnn_*.pt``).

A model file is a ``torch.save`` dict read back with ``weights_only=True`` (no
pickled code): ``format`` (``MODEL_FORMAT``), ``network`` and ``input`` (the
configs' fields), ``state_dict``, and JSON-ready ``train`` and ``metrics``. A
file of another format version is refused with one line naming the file and the
field.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch

from core.cnn.network import GraspNet, NetworkConfig
from core.cnn.preprocess import InputConfig
from core.errors import FieldError

MODEL_FORMAT = "grasplab.cnn_model/1"


class ModelFormatError(FieldError):
    """A model file is missing, of another version, or broken."""


@dataclass
class LoadedModel:
    """A network ready for inference.

    Attributes:
        net: the network in eval mode.
        input: its input settings.
        path: the file it came from.
        train: the training settings it was made with.
        metrics: the figures stored with it.
    """

    net: GraspNet
    input: InputConfig
    path: str = ""
    train: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    _inference: GraspNet | None = field(default=None, repr=False, compare=False)

    @property
    def head(self) -> str:
        """``direct`` or ``grid``."""
        return self.net.config.head

    def inference_net(self) -> GraspNet:
        """``net`` folded for inference (``network.inference_copy``), made on the first call.

        Made from the weights ``net`` has then: a model is not trained further once loaded
        (``core.cnn.train`` builds its ``LoadedModel`` after the last step).
        """
        if self._inference is None:
            from core.cnn.network import inference_copy

            self._inference = inference_copy(self.net)
        return self._inference


def save_model(
    path: str | os.PathLike[str], net: GraspNet, input_config: InputConfig,
    train: dict[str, Any] | None = None, metrics: dict[str, Any] | None = None,
) -> Path:
    """Write a model file; returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": MODEL_FORMAT,
        "network": net.config.to_dict(),
        "input": asdict(input_config),
        "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
        "train": train or {},
        "metrics": metrics or {},
    }
    torch.save(payload, path)
    return path


def load_model(path: str | os.PathLike[str]) -> LoadedModel:
    """Read a model file into an eval-mode network.

    Raises:
        ModelFormatError: missing file, another format version, or mismatched weights.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFormatError(str(path), "file", "not found (run `make cnn-model` or `grasplab cnn train`)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a broken file
        raise ModelFormatError(str(path), "file", f"not a readable torch model file ({type(exc).__name__})") from None
    if not isinstance(payload, dict):
        raise ModelFormatError(str(path), "format", f"expected a dict with format {MODEL_FORMAT!r}")
    if payload.get("format") != MODEL_FORMAT:
        raise ModelFormatError(str(path), "format", f"expected {MODEL_FORMAT!r}, got {payload.get('format')!r}")
    try:
        net_config = NetworkConfig(**{**payload["network"], "widths": tuple(payload["network"]["widths"])})
        input_config = InputConfig(**payload["input"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFormatError(str(path), "network/input", f"bad configuration ({exc})") from None
    net = GraspNet(net_config)
    try:
        net.load_state_dict(payload["state_dict"])
    except (KeyError, RuntimeError) as exc:
        first = str(exc).splitlines()[0]
        raise ModelFormatError(str(path), "state_dict", f"does not match the network ({first})") from None
    net.eval()
    return LoadedModel(net, input_config, str(path), dict(payload.get("train", {})), dict(payload.get("metrics", {})))
