"""Cornell grasp dataset files, both ways: ``pcdNNNNr.png``, ``pcdNNNNd.tiff``, ``cpos`` / ``cneg``.

The layout of the Cornell grasping dataset (Jiang et al. 2011; seed 002 §3.1), as
the learned-grasp literature reads it (GG-CNN, GR-ConvNet), one image ``NNNN`` at a
time, all files side by side in one folder:

=====================  ==========================================================
``pcdNNNNr.png``       8-bit RGB image (640×480 in the real set)
``pcdNNNNd.tiff``      32-bit float depth, metres, same size; 0 or NaN = no reading
                       (the real set ships point clouds; GG-CNN's
                       ``generate_cornell_depth`` makes these tiffs from them)
``pcdNNNN.txt``        read when there is no tiff: the real set's ASCII point
                       cloud (PCD v0.7, fields ``x y z rgb index``, millimetres);
                       pixel = ``index`` (row · W + column), depth = the point's distance
``pcdNNNNcpos.txt``    positive rectangles: 4 lines per rectangle, ``x y`` each
                       (column, row, px), corners in order, p0 → p1 along the
                       gripper's closing axis
``pcdNNNNcneg.txt``    negative rectangles, same layout
=====================  ==========================================================

Rectangles with a NaN corner (the real set has a few) are skipped, as GG-CNN does.
A malformed line raises a :class:`~core.errors.FieldError` naming the file and the line.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from core.cnn.rectangles import Rectangles
from core.errors import FieldError

RGB_SUFFIX = "r.png"
DEPTH_SUFFIX = "d.tiff"
CLOUD_SUFFIX = ".txt"
POSITIVE_SUFFIX = "cpos.txt"
NEGATIVE_SUFFIX = "cneg.txt"
CORNELL_CLOUD_UNIT = 0.001  # m per unit of the real set's point clouds (mm)
_STEM = re.compile(r"^(pcd\d+)r\.png$")


class CornellFormatError(FieldError):
    """A Cornell file or line is missing or malformed."""


@dataclass(frozen=True, eq=False)
class CornellImage:
    """One Cornell sample.

    Attributes:
        name: the file stem, e.g. ``pcd0100``.
        rgb: (H, W, 3) uint8 colour image.
        depth: (H, W) float32 depth, m; NaN = no reading.
        positives: the positive (graspable) rectangles, image px.
        negatives: the negative rectangles, image px.
    """

    name: str
    rgb: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32]
    positives: Rectangles
    negatives: Rectangles


def read_rectangles(path: str | os.PathLike[str]) -> Rectangles:
    """Rectangles of a ``cpos.txt`` / ``cneg.txt`` file (4 ``x y`` lines each).

    Raises:
        CornellFormatError: a line that is not two numbers, or a count of lines that
            is not a multiple of 4 (naming the file and the line).
    """
    path = Path(path)
    points: list[tuple[float, float]] = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split()
        try:
            if len(fields) != 2:
                raise ValueError
            x, y = float(fields[0]), float(fields[1])
        except ValueError:
            raise CornellFormatError(
                str(path), f"line {number}", f"expected two numbers 'x y', got {line.strip()!r}"
            ) from None
        points.append((x, y))
    if len(points) % 4:
        raise CornellFormatError(
            str(path), f"line {len(points)}", f"expected 4 corner lines per rectangle, got {len(points)} lines"
        )
    quads = np.asarray(points, dtype=np.float64).reshape(-1, 4, 2)
    quads = quads[np.all(np.isfinite(quads), axis=(1, 2))]
    return Rectangles.from_corners(quads)


def write_rectangles(path: str | os.PathLike[str], rectangles: Rectangles) -> Path:
    """Write rectangles as 4 ``x y`` corner lines each (Cornell order); returns the path."""
    path = Path(path)
    lines = [f"{x:.3f} {y:.3f}" for quad in rectangles.corners() for x, y in quad]
    path.write_text("".join(line + "\n" for line in lines))
    return path


def _read_cloud_depth(path: Path, shape: tuple[int, int]) -> npt.NDArray[np.float32]:
    """Depth image from the real set's ASCII PCD (fields x y z rgb index, mm)."""
    depth = np.full(shape, np.nan, dtype=np.float32)
    in_data = False
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not in_data:
            in_data = line.startswith("DATA")
            if in_data and "ascii" not in line:
                raise CornellFormatError(str(path), f"line {number}", "expected 'DATA ascii'")
            continue
        fields = line.split()
        if not fields:
            continue
        try:
            x, y, z = (float(v) for v in fields[:3])
            index = int(float(fields[4]))
        except (ValueError, IndexError):
            raise CornellFormatError(
                str(path), f"line {number}", f"expected 'x y z rgb index', got {line.strip()!r}"
            ) from None
        row, col = divmod(index, shape[1])
        if not (0 <= row < shape[0] and 0 <= col < shape[1]):
            raise CornellFormatError(str(path), f"line {number}", f"index {index} outside the {shape[1]}×{shape[0]} image")
        depth[row, col] = math.sqrt(x * x + y * y + z * z) * CORNELL_CLOUD_UNIT
    if not in_data:
        raise CornellFormatError(str(path), "DATA", "no 'DATA ascii' line")
    return depth


def read_image(folder: str | os.PathLike[str], stem: str) -> CornellImage:
    """Read sample ``stem`` (e.g. ``pcd0100``) from a Cornell folder.

    Raises:
        CornellFormatError: a missing or unreadable file, a depth image of another
            size than the RGB image, or a malformed rectangle line.
    """
    folder = Path(folder)
    rgb_path = folder / f"{stem}{RGB_SUFFIX}"
    bgr = cv2.imread(str(rgb_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise CornellFormatError(str(rgb_path), "image", "missing or not a readable PNG")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    depth_path = folder / f"{stem}{DEPTH_SUFFIX}"
    cloud_path = folder / f"{stem}{CLOUD_SUFFIX}"
    if depth_path.is_file():
        depth = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
        if depth is None or depth.ndim != 2:
            raise CornellFormatError(str(depth_path), "image", "expected a single-channel float TIFF")
        if depth.shape != rgb.shape[:2]:
            raise CornellFormatError(
                str(depth_path), "size",
                f"depth image is {depth.shape[1]}×{depth.shape[0]}, expected {rgb.shape[1]}×{rgb.shape[0]} like {rgb_path.name}",
            )
        depth = depth.astype(np.float32)
        depth[~(np.isfinite(depth) & (depth > 0))] = np.nan
    elif cloud_path.is_file():
        depth = _read_cloud_depth(cloud_path, rgb.shape[:2])
    else:
        raise CornellFormatError(str(depth_path), "image", f"missing (and no point cloud {cloud_path.name})")
    positive_path = folder / f"{stem}{POSITIVE_SUFFIX}"
    if not positive_path.is_file():
        raise CornellFormatError(str(positive_path), "file", "missing")
    negative_path = folder / f"{stem}{NEGATIVE_SUFFIX}"
    negatives = read_rectangles(negative_path) if negative_path.is_file() else Rectangles.empty()
    return CornellImage(stem, rgb, depth, read_rectangles(positive_path), negatives)


def list_images(folder: str | os.PathLike[str]) -> list[str]:
    """The sample stems (``pcdNNNN``) of a Cornell folder, sorted; searched recursively."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CornellFormatError(str(folder), "folder", "not a directory")
    stems = sorted(
        str(path.relative_to(folder).parent / match.group(1))
        for path in folder.rglob(f"pcd*{RGB_SUFFIX}")
        if (match := _STEM.match(path.name))
    )
    return [stem.removeprefix("./") for stem in stems]


def write_image(folder: str | os.PathLike[str], image: CornellImage) -> Path:
    """Write one sample's four files into ``folder`` (created); returns the RGB path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if image.depth.shape != image.rgb.shape[:2]:
        raise ValueError(f"CornellImage.depth: expected {image.rgb.shape[:2]} like rgb, got {image.depth.shape}")
    rgb_path = folder / f"{image.name}{RGB_SUFFIX}"
    cv2.imwrite(str(rgb_path), cv2.cvtColor(image.rgb, cv2.COLOR_RGB2BGR))
    depth = np.where(np.isfinite(image.depth), image.depth, 0.0).astype(np.float32)
    cv2.imwrite(str(folder / f"{image.name}{DEPTH_SUFFIX}"), depth)
    write_rectangles(folder / f"{image.name}{POSITIVE_SUFFIX}", image.positives)
    write_rectangles(folder / f"{image.name}{NEGATIVE_SUFFIX}", image.negatives)
    return rgb_path
