"""Several depth captures of one static scene (seed 003 §4.3): reading, writing, fusing them.

A scene folder may hold K captures beside ``depth.png``: ``depth_0.png`` … ``depth_{K-1}.png``,
each 16-bit like ``depth.png`` (same H×W, same ``depth_scale``). ``grasplab plan --captures K
--temporal median|mean|mode`` fuses the first K of them into one depth map before planning.

Fusion, per pixel over its valid readings:

- ``median`` and ``mean``: :func:`core.depth.temporal_filter`;
- ``mode``: seed 003's "low-pass rate wave method [that] extract[s] the waveform with the
  highest weight ratio", read as the mode of a smoothed histogram: each reading counts the
  readings within ``bandwidth`` of it (a box kernel, i.e. a low-pass histogram); the
  reading with the most wins (ties: the nearer depth), and the result is the mean of the
  readings within ``bandwidth`` of it. Unlike the mean it ignores a minority of outliers;
  unlike the median it follows the densest cluster when the readings are bimodal.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from core.depth import invalid_mask, temporal_filter
from core.errors import FieldError

TEMPORAL_FUSIONS: tuple[str, ...] = ("median", "mean", "mode")
CAPTURE_PATTERN = "depth_{index}.png"
_CAPTURE_RE = re.compile(r"^depth_(\d+)\.png$")
DEFAULT_MODE_BANDWIDTH = 0.002  # m: twice the 1 mm depth.png unit, under the ±5 mm noise of seed 003 Fig. 18
_MODE_CHUNK = 32768  # pixels per block of the K×K comparison (bounds memory at K = 20)


def temporal_mode(
    depths: npt.ArrayLike, bandwidth: float = DEFAULT_MODE_BANDWIDTH, min_count: int = 1
) -> npt.NDArray[np.float32]:
    """Per-pixel mode of K captures (see the module docstring).

    Args:
        depths: (K, H, W) metres; NaN or <= 0 invalid.
        bandwidth: half-width of the histogram's box kernel, m, > 0.
        min_count: a pixel with fewer valid readings is invalid (NaN), 1 <= it <= K.

    Returns:
        (H, W) float32 metres.
    """
    stack = np.asarray(depths, dtype=np.float64)
    if stack.ndim != 3 or stack.shape[0] < 1:
        raise ValueError(f"depths: expected a (K, H, W) stack with K >= 1, got shape {stack.shape}")
    if not (np.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth: expected a positive number of metres, got {bandwidth!r}")
    n_captures, height, width = stack.shape
    if not isinstance(min_count, int) or not 1 <= min_count <= n_captures:
        raise ValueError(f"min_count: expected an integer in 1..{n_captures}, got {min_count!r}")
    values = stack.reshape(n_captures, -1).copy()
    values[invalid_mask(values)] = np.nan
    out = np.full(values.shape[1], np.nan)
    for start in range(0, values.shape[1], _MODE_CHUNK):
        block = values[:, start : start + _MODE_CHUNK]  # (K, P)
        valid = ~np.isnan(block)
        close = np.abs(block[:, None, :] - block[None, :, :]) <= bandwidth  # (K, K, P); NaN compares False
        support = close.sum(axis=1)  # readings within the band of each reading
        support = np.where(valid, support, -1)
        # Ties go to the nearer depth: order by (support, -depth).
        nearer = np.where(valid, block, np.inf)
        rank = np.lexsort((nearer, -support), axis=0)[0]
        columns = np.arange(block.shape[1])
        winner = block[rank, columns]
        in_band = np.abs(block - winner) <= bandwidth
        count = in_band.sum(axis=0)
        fused = np.where(count > 0, np.where(in_band, block, 0.0).sum(axis=0) / np.maximum(count, 1), np.nan)
        enough = valid.sum(axis=0) >= min_count
        out[start : start + _MODE_CHUNK] = np.where(enough, fused, np.nan)
    return out.reshape(height, width).astype(np.float32)


def fuse_captures(depths: npt.ArrayLike, fusion: str = "median", min_count: int = 1) -> npt.NDArray[np.float32]:
    """(H, W) float32: K captures (K, H, W) metres fused by ``median``, ``mean`` or ``mode``."""
    if fusion not in TEMPORAL_FUSIONS:
        raise ValueError(f"temporal: expected one of {TEMPORAL_FUSIONS}, got {fusion!r}")
    if fusion == "mode":
        return temporal_mode(depths, min_count=min_count)
    return temporal_filter(depths, mode=fusion, min_count=min_count)  # type: ignore[arg-type]


def capture_files(scene_dir: str | Path) -> list[Path]:
    """``depth_0.png`` … of a scene folder, in index order; a gap in the numbering is an error."""
    folder = Path(scene_dir)
    found = sorted(
        (int(m.group(1)), p) for p in folder.iterdir() if (m := _CAPTURE_RE.match(p.name))
    ) if folder.is_dir() else []
    for expected, (index, path) in enumerate(found):
        if index != expected:
            raise FieldError(str(folder), CAPTURE_PATTERN.format(index=expected), f"missing (found {path.name})")
    return [path for _, path in found]


def load_captures(
    scene_dir: str | Path, count: int, shape: tuple[int, int], depth_scale: float
) -> npt.NDArray[np.float32]:
    """The first ``count`` captures of a scene folder as a (count, H, W) float32 stack, m (NaN invalid).

    Raises:
        FieldError: fewer than ``count`` captures, an unreadable or non-16-bit file, or a
            capture whose size differs from the scene's (the file and the field named).
    """
    files = capture_files(scene_dir)
    if count < 1:
        raise FieldError(str(scene_dir), "--captures", f"expected at least 1, got {count}")
    if len(files) < count:
        raise FieldError(
            str(scene_dir), CAPTURE_PATTERN.format(index=len(files)),
            f"missing: --captures {count} needs depth_0.png..depth_{count - 1}.png, the folder has {len(files)}",
        )
    stack = np.empty((count, *shape), dtype=np.float32)
    for k, path in enumerate(files[:count]):
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None or image.dtype != np.uint16 or image.ndim != 2:
            raise FieldError(str(path), "depth", "expected a 16-bit single-channel PNG")
        if image.shape != shape:
            raise FieldError(
                str(path), "size", f"expected {shape[1]}x{shape[0]} like depth.png, got {image.shape[1]}x{image.shape[0]}"
            )
        depth = image.astype(np.float32) / np.float32(depth_scale)
        depth[image == 0] = np.nan
        stack[k] = depth
    return stack


def save_captures(scene_dir: str | Path, depths: npt.ArrayLike, depth_scale: float) -> list[Path]:
    """Write a (K, H, W) metre stack as ``depth_0.png`` … (16-bit, ``depth_scale`` units, 0 = invalid)."""
    folder = Path(scene_dir)
    folder.mkdir(parents=True, exist_ok=True)
    stack = np.asarray(depths, dtype=np.float64)
    if stack.ndim != 3:
        raise ValueError(f"depths: expected a (K, H, W) stack, got shape {stack.shape}")
    paths = []
    for k, depth in enumerate(stack):
        units = np.where(np.isfinite(depth) & (depth > 0), np.rint(depth * depth_scale), 0)
        path = folder / CAPTURE_PATTERN.format(index=k)
        cv2.imwrite(str(path), np.clip(units, 0, np.iinfo(np.uint16).max).astype(np.uint16))
        paths.append(path)
    return paths


def scene_with_captures(scene, scene_dir: str | Path | None, count: int, fusion: str = "median"):  # -> Scene
    """``scene`` with its depth replaced by its first ``count`` captures fused by ``fusion``.

    ``count == 1`` returns ``scene`` unchanged (its ``depth.png``).

    Raises:
        FieldError: the scene has no folder, or too few or mismatched captures (file and field named).
    """
    if count == 1:
        return scene
    if scene_dir is None or not Path(scene_dir).is_dir():
        raise FieldError(f"scene {scene.name!r}", "--captures", "captures are read from a scene folder (depth_0.png ...)")
    if fusion not in TEMPORAL_FUSIONS:
        raise FieldError(f"scene {scene.name!r}", "--temporal", f"expected one of {TEMPORAL_FUSIONS}, got {fusion!r}")
    stack = load_captures(scene_dir, count, scene.shape, scene.depth_scale)
    return scene.with_depth(fuse_captures(stack, fusion))
