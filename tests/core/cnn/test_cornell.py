"""Cornell files both ways: a round trip, the real set's point clouds, and one-line errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from core.cnn.cornell import (
    CornellFormatError,
    CornellImage,
    list_images,
    read_image,
    read_rectangles,
    write_image,
)
from core.cnn.rectangles import Rectangles


def _image(name: str = "pcd0100", seed: int = 0) -> CornellImage:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 0.8, (48, 64)).astype(np.float32)
    depth[3, 4] = np.nan
    positives = Rectangles(rng.uniform(10, 50, (3, 2)), rng.uniform(-1.5, 1.5, 3), rng.uniform(5, 30, 3),
                           rng.uniform(5, 15, 3))
    negatives = Rectangles(rng.uniform(10, 50, (2, 2)), rng.uniform(-1.5, 1.5, 2), rng.uniform(5, 30, 2),
                           rng.uniform(5, 15, 2))
    return CornellImage(name, rgb, depth, positives, negatives)


def test_round_trip(tmp_path: Path):
    images = [_image("pcd0100", 0), _image("pcd0101", 1)]
    for image in images:
        write_image(tmp_path, image)
    assert list_images(tmp_path) == ["pcd0100", "pcd0101"]
    for image in images:
        back = read_image(tmp_path, image.name)
        np.testing.assert_array_equal(back.rgb, image.rgb)
        np.testing.assert_array_equal(np.isnan(back.depth), np.isnan(image.depth))
        np.testing.assert_allclose(back.depth, image.depth, equal_nan=True)
        for got, want in ((back.positives, image.positives), (back.negatives, image.negatives)):
            np.testing.assert_allclose(got.centre, want.centre, atol=2e-3)
            np.testing.assert_allclose(got.width, want.width, atol=2e-3)
            np.testing.assert_allclose(got.height, want.height, atol=2e-3)
            np.testing.assert_allclose(np.cos(2 * got.angle), np.cos(2 * want.angle), atol=1e-3)
            np.testing.assert_allclose(np.sin(2 * got.angle), np.sin(2 * want.angle), atol=1e-3)
    # Exported again, the files are the same bytes.
    again = tmp_path / "again"
    write_image(again, read_image(tmp_path, "pcd0100"))
    assert (again / "pcd0100cpos.txt").read_text() == (tmp_path / "pcd0100cpos.txt").read_text()


def test_rectangle_file_layout(tmp_path: Path):
    path = tmp_path / "pcd0001cpos.txt"
    path.write_text("10 20\n50 20\n50 30\n10 30\n\nnan nan\n1 1\n2 2\n3 3\n")
    rects = read_rectangles(path)  # the NaN rectangle is skipped
    assert len(rects) == 1
    np.testing.assert_allclose(rects.params(), [[30, 25, 0, 10, 40]])


def test_malformed_line_names_file_and_line(tmp_path: Path):
    path = tmp_path / "pcd0001cpos.txt"
    path.write_text("10 20\n50 20\n50 x30\n10 30\n")
    with pytest.raises(CornellFormatError, match=r"pcd0001cpos\.txt: line 3: expected two numbers"):
        read_rectangles(path)
    path.write_text("10 20\n50 20 7\n")
    with pytest.raises(CornellFormatError, match="line 2"):
        read_rectangles(path)
    path.write_text("10 20\n50 20\n50 30\n")
    with pytest.raises(CornellFormatError, match="4 corner lines per rectangle"):
        read_rectangles(path)


def test_depth_of_another_size_is_refused(tmp_path: Path):
    write_image(tmp_path, _image())
    cv2.imwrite(str(tmp_path / "pcd0100d.tiff"), np.ones((40, 64), np.float32))
    with pytest.raises(CornellFormatError, match=r"pcd0100d\.tiff: size: depth image is 64×40, expected 64×48"):
        read_image(tmp_path, "pcd0100")


def test_missing_files_are_named(tmp_path: Path):
    write_image(tmp_path, _image())
    (tmp_path / "pcd0100cpos.txt").unlink()
    with pytest.raises(CornellFormatError, match=r"pcd0100cpos\.txt: file: missing"):
        read_image(tmp_path, "pcd0100")
    (tmp_path / "pcd0100d.tiff").unlink()
    with pytest.raises(CornellFormatError, match=r"pcd0100d\.tiff"):
        read_image(tmp_path, "pcd0100")


def test_real_set_point_cloud_gives_the_depth(tmp_path: Path):
    image = _image()
    write_image(tmp_path, image)
    (tmp_path / "pcd0100d.tiff").unlink()
    # Two points of the real set's ASCII PCD: x y z rgb index (mm); index = row * W + col (W = 64 here, 640 in the real set).
    header = "# .PCD v.7\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\nPOINTS 2\nDATA ascii\n"
    (tmp_path / "pcd0100.txt").write_text(header + "0 0 600 0 130\n300 400 0 0 650\n")
    depth = read_image(tmp_path, "pcd0100").depth
    assert depth[2, 2] == pytest.approx(0.6)
    assert depth[10, 10] == pytest.approx(0.5)
    assert np.isnan(depth).sum() == depth.size - 2
    (tmp_path / "pcd0100.txt").write_text(header + "0 0 600 0\n")
    with pytest.raises(CornellFormatError, match=r"pcd0100\.txt: line 6"):
        read_image(tmp_path, "pcd0100")
