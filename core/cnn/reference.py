"""A naive numpy forward pass of the grasp network (eval mode): the oracle and the benchmark's baseline.

It shares no code with torch's kernels: convolutions are explicit sums over the kernel
taps (one matrix product per tap), batch norm uses the running statistics, max pooling
takes the maximum over shifted views. ``reference_forward(net_state, config, x)`` equals
``GraspNet(config).eval()(x)`` up to float rounding (tests hold it).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from core.cnn.network import NetworkConfig

BN_EPS = 1e-5  # torch.nn.BatchNorm2d's default


def _conv(x: npt.NDArray[np.float64], w: npt.NDArray[np.float64], b: npt.NDArray[np.float64] | None,
          stride: int, padding: int) -> npt.NDArray[np.float64]:
    """(C, H, W) * (O, C, k, k) -> (O, H', W'), zero padding."""
    _, H, W = x.shape
    O, _, k, _ = w.shape
    xp = np.pad(x, ((0, 0), (padding, padding), (padding, padding)))
    Ho = (H + 2 * padding - k) // stride + 1
    Wo = (W + 2 * padding - k) // stride + 1
    out = np.zeros((O, Ho, Wo))
    for i in range(k):
        for j in range(k):
            patch = xp[:, i : i + stride * Ho : stride, j : j + stride * Wo : stride]  # (C, Ho, Wo)
            out += np.tensordot(w[:, :, i, j], patch, axes=(1, 0))
    if b is not None:
        out += b[:, None, None]
    return out


def _bn(x: npt.NDArray[np.float64], s: Mapping[str, npt.NDArray[np.float64]], name: str) -> npt.NDArray[np.float64]:
    scale = s[f"{name}.weight"] / np.sqrt(s[f"{name}.running_var"] + BN_EPS)
    return (x - s[f"{name}.running_mean"][:, None, None]) * scale[:, None, None] + s[f"{name}.bias"][:, None, None]


def _maxpool(x: npt.NDArray[np.float64], k: int = 3, stride: int = 2, padding: int = 1) -> npt.NDArray[np.float64]:
    C, H, W = x.shape
    xp = np.pad(x, ((0, 0), (padding, padding), (padding, padding)), constant_values=-np.inf)
    Ho = (H + 2 * padding - k) // stride + 1
    Wo = (W + 2 * padding - k) // stride + 1
    out = np.full((C, Ho, Wo), -np.inf)
    for i in range(k):
        for j in range(k):
            out = np.maximum(out, xp[:, i : i + stride * Ho : stride, j : j + stride * Wo : stride])
    return out


def _block(x: npt.NDArray[np.float64], s: Mapping[str, npt.NDArray[np.float64]], name: str, stride: int) -> npt.NDArray[np.float64]:
    relu = lambda a: np.maximum(a, 0.0)  # noqa: E731
    y = relu(_bn(_conv(x, s[f"{name}.conv1.weight"], None, stride, 1), s, f"{name}.bn1"))
    y = _bn(_conv(y, s[f"{name}.conv2.weight"], None, 1, 1), s, f"{name}.bn2")
    if f"{name}.shortcut.0.weight" in s:
        x = _bn(_conv(x, s[f"{name}.shortcut.0.weight"], None, stride, 0), s, f"{name}.shortcut.1")
    return relu(y + x)


def reference_forward(state: Mapping[str, npt.ArrayLike], config: NetworkConfig,
                      x: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
    """The network's eval-mode output for one input.

    Args:
        state: the network's ``state_dict`` as arrays (name -> array).
        config: its shape.
        x: (3, S, S) RG-D input.

    Returns:
        ``direct``: (6,); ``grid``: (7, S/16, S/16).
    """
    if config.head not in ("direct", "grid"):
        raise ValueError(f"reference_forward: head {config.head!r} is not written out here (direct and grid are)")
    s = {k: np.asarray(v, dtype=np.float64) for k, v in state.items()}
    y = np.asarray(x, dtype=np.float64)
    y = np.maximum(_bn(_conv(y, s["stem.0.weight"], None, 2, 2), s, "stem.1"), 0.0)
    y = _maxpool(y)
    for index, stride in enumerate((1, 2, 2, 1)):
        y = _block(y, s, f"stages.{index}", stride)
    if config.head == "direct":
        pooled = y.mean(axis=(1, 2))
        hidden = np.maximum(s["head.2.weight"] @ pooled + s["head.2.bias"], 0.0)
        return s["head.5.weight"] @ hidden + s["head.5.bias"]
    y = np.maximum(_conv(y, s["head.0.weight"], s["head.0.bias"], 1, 1), 0.0)
    return _conv(y, s["head.2.weight"], s["head.2.bias"], 1, 0)
