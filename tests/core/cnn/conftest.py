"""Small synthetic Cornell folders: a bar on a table per image, positives across the bar."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.cnn.cornell import CornellImage, write_image
from core.cnn.rectangles import Rectangles

IMAGE_H, IMAGE_W = 96, 128  # px
TABLE_DEPTH = 0.7  # m
BAR_HEIGHT = 0.05  # m above the table


def bar_image(name: str, seed: int) -> CornellImage:
    """A dark table with a red bar (random centre and direction); positives grip it across."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform([44, 36], [84, 60])
    axis = rng.uniform(-np.pi / 2, np.pi / 2)
    bar = Rectangles(centre[None], np.array([axis]), np.array([40.0]), np.array([10.0]))
    v, u = np.mgrid[0:IMAGE_H, 0:IMAGE_W]
    offset = np.stack([u - centre[0], v - centre[1]], axis=-1)
    along = offset @ np.array([np.cos(axis), np.sin(axis)])
    across = offset @ np.array([-np.sin(axis), np.cos(axis)])
    on_bar = (np.abs(along) <= 20) & (np.abs(across) <= 5)
    rgb = np.full((IMAGE_H, IMAGE_W, 3), 40, np.uint8)
    rgb[on_bar] = (220, 60, 30)
    depth = np.full((IMAGE_H, IMAGE_W), TABLE_DEPTH, np.float32)
    depth[on_bar] = TABLE_DEPTH - BAR_HEIGHT
    shifts = np.array([-10.0, 0.0, 10.0])
    d = np.array([np.cos(axis), np.sin(axis)])
    positives = Rectangles(centre + shifts[:, None] * d, np.full(3, axis + np.pi / 2), np.full(3, 22.0),
                           np.full(3, 8.0))
    negatives = Rectangles(centre[None] + 30 * np.array([[-d[1], d[0]]]), np.array([axis]), np.array([20.0]),
                           np.array([8.0]))
    del bar
    return CornellImage(name, rgb, depth, positives, negatives)


def write_bar_folder(folder: Path, count: int, seed: int = 0) -> Path:
    """``count`` bar images with meta files (scene ``bar_i``, one object each) in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        image = bar_image(f"pcd{i:04d}", seed * 1000 + i)
        write_image(folder, image)
        meta = {"scene": f"bar_{i:03d}", "objects": [{"urdf": f"bar_object_{i % 7}"}]}
        (folder / f"pcd{i:04d}meta.json").write_text(json.dumps(meta))
    return folder


@pytest.fixture
def bar_folder(tmp_path: Path) -> Path:
    """24 synthetic bar images in Cornell format."""
    return write_bar_folder(tmp_path / "bars", 24)
