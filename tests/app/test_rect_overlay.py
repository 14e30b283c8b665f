"""The CNN rectangles on the Images panel (``app.rect_overlay``): hand-computed corners are drawn,
the labeled rectangles of a scene folder are read and judged by the rectangle metric."""

from __future__ import annotations

import numpy as np
import pytest

from app.rect_overlay import (
    NEGATIVE_FILE,
    POSITIVE_FILE,
    RectStyle,
    draw_rectangles,
    labeled_rectangles,
    rectangle_images,
    top_count,
)
from core.cnn.cornell import CornellFormatError, write_rectangles
from core.cnn.rectangles import Rectangles

MAGENTA = (255, 0, 255)


def blank(width: int = 100, height: int = 80) -> np.ndarray:
    return np.zeros((height, width, 3), dtype=np.uint8)


def coloured(image: np.ndarray, u: int, v: int, colour=MAGENTA) -> bool:
    return tuple(int(c) for c in image[v, u]) == tuple(colour)


def test_an_axis_aligned_rectangle_colours_its_hand_computed_corners_and_nothing_inside() -> None:
    # centre (50, 40), closing axis along +u, width 40 (opening), height 20 (jaw):
    # corners (30, 30), (70, 30), (70, 50), (30, 50).
    rect = Rectangles(np.array([[50.0, 40.0]]), np.array([0.0]), np.array([40.0]), np.array([20.0]))
    image = draw_rectangles(blank(), rect, MAGENTA, side=1, jaw=1)
    for u, v in ((30, 30), (70, 30), (70, 50), (30, 50)):
        assert coloured(image, u, v), (u, v)
    for u, v in ((50, 30), (50, 50), (30, 40), (70, 40)):  # the middle of each side
        assert coloured(image, u, v), (u, v)
    assert not coloured(image, 50, 40)  # the centre
    assert not coloured(image, 29, 29) and not coloured(image, 71, 51)  # just outside
    assert int((image.sum(axis=2) > 0).sum()) == 2 * 41 + 2 * 19  # the outline only


def test_a_rectangle_turned_90_degrees_swaps_its_sides() -> None:
    # θ = 90°: the closing axis along +v, so the corners are (60, 20), (60, 60), (40, 60), (40, 20).
    rect = Rectangles(np.array([[50.0, 40.0]]), np.array([np.pi / 2]), np.array([40.0]), np.array([20.0]))
    image = draw_rectangles(blank(), rect, MAGENTA, side=1, jaw=1)
    for u, v in ((60, 20), (60, 60), (40, 60), (40, 20)):
        assert coloured(image, u, v), (u, v)
    assert not coloured(image, 30, 30) and not coloured(image, 70, 50)  # the unturned corners


def test_the_jaws_are_thicker_and_the_scale_maps_image_to_panel_pixels() -> None:
    rect = Rectangles(np.array([[100.0, 80.0]]), np.array([0.0]), np.array([80.0]), np.array([40.0]))
    image = draw_rectangles(blank(), rect, MAGENTA, side=1, jaw=3, scale=0.5)  # corners (30, 30) .. (70, 50)
    assert coloured(image, 30, 30) and coloured(image, 70, 50)
    assert coloured(image, 31, 40) and coloured(image, 29, 40)  # jaw side u = 30, 3 px wide
    assert not coloured(image, 50, 31) and not coloured(image, 50, 29)  # closing side v = 30, 1 px wide


def test_top_count() -> None:
    assert [top_count(o, 7) for o in ("top 1", "top 5", "top 10", "all")] == [1, 5, 7, 7]


def test_labeled_rectangles_are_read_from_the_scene_folder_and_judged(tmp_path) -> None:
    assert labeled_rectangles(tmp_path) is None and labeled_rectangles(None) is None
    positive = Rectangles(np.array([[50.0, 40.0]]), np.array([0.0]), np.array([40.0]), np.array([20.0]))
    negative = Rectangles(np.array([[20.0, 20.0]]), np.array([0.5]), np.array([10.0]), np.array([8.0]))
    write_rectangles(tmp_path / POSITIVE_FILE, positive)
    write_rectangles(tmp_path / NEGATIVE_FILE, negative)
    labeled = labeled_rectangles(tmp_path)
    assert labeled is not None and len(labeled.positives) == 1 and len(labeled.negatives) == 1
    np.testing.assert_allclose(labeled.positives.centre, positive.centre)
    style = RectStyle()
    keys = np.array(["cnn:50,40,0,20,40", "cnn:50,40,45,20,40"])  # the positive itself, and it turned 45°
    panel = blank()
    images = rectangle_images(panel, 1.0, keys, np.array([0, 1]), 1, "top 1", labeled, style)
    assert not panel.any()  # the panel's image is not drawn on
    assert "**correct**" in images.legend and "1 graspable" in images.legend
    assert coloured(images.predicted, 35, 50, style.predicted)  # the top-1, amber (its bottom side)
    assert images.labeled is not None and coloured(images.labeled, 30, 30, style.positive)
    turned = Rectangles(np.array([[50.0, 40.0]]), np.array([np.pi / 4]), np.array([40.0]), np.array([20.0]))
    u, v = np.rint(turned.corners()[0, 0]).astype(int)
    assert coloured(images.predicted, u, v, style.selected)  # the selected (second) one, magenta
    worse = rectangle_images(panel, 1.0, keys, np.array([1, 0]), None, "all", labeled, style)
    assert "**not correct**" in worse.legend  # top-1 rotated 45° (> 30°)


def test_a_malformed_labeled_file_names_the_file_and_line(tmp_path) -> None:
    (tmp_path / POSITIVE_FILE).write_text("10 10\n20 x\n")
    with pytest.raises(CornellFormatError, match=r"cpos\.txt.*line 2"):
        labeled_rectangles(tmp_path)
