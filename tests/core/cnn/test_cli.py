"""`grasplab cnn ...` end to end through the real entry point: JSON on stdout, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from core.cnn.cornell import list_images, read_image
from tests.core.cnn.conftest import write_bar_folder

REPO = Path(__file__).resolve().parents[3]


def _grasplab(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", "from app.cli import entrypoint; entrypoint()", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def _one_line_error(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("grasplab: error:")]
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


def test_stats_train_evaluate_export(tmp_path: Path):
    data = write_bar_folder(tmp_path / "bars", 16)
    stats = json.loads(_grasplab("cnn", "stats", str(data)).stdout)
    assert sum(s["images"] for s in stats["splits"].values()) == 16
    model = tmp_path / "m.pt"
    result = _grasplab("cnn", "train", str(data), "--out", str(model), "--epochs", "2", "--threads", "1",
                       "--checkpoints", str(tmp_path / "ckpt"), "--checkpoint-every", "1", "--no-progress")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["epochs"] == 2 and len(report["loss"]) == 2 and model.is_file()
    assert (tmp_path / "ckpt" / "epoch_002.pt").is_file()
    result = _grasplab("cnn", "evaluate", str(data), "--model", str(model), "--split", "train", "--no-baselines")
    assert result.returncode == 0, result.stderr
    train_split = json.loads(result.stdout)["splits"]["train"]
    assert train_split["cnn"]["images"] == train_split["images_with_positives"] > 0
    out = tmp_path / "exported"
    result = _grasplab("cnn", "export", "single_000", "--out", str(out), "--model", str(model), "--top", "2")
    assert result.returncode == 0, result.stderr
    assert list_images(out) == ["pcd0000"]
    image = read_image(out, "pcd0000")
    assert len(image.positives) == 2 and image.rgb.shape == (480, 640, 3)
    assert np.isfinite(image.depth).any()


def test_bad_inputs_are_one_line_errors(tmp_path: Path):
    data = write_bar_folder(tmp_path / "bars", 2)
    (data / "pcd0001cpos.txt").write_text("1 2\n3 4\n5 six\n7 8\n")
    line = _one_line_error(_grasplab("cnn", "stats", str(data)))
    assert "pcd0001cpos.txt: line 3: expected two numbers" in line
    (data / "pcd0001cpos.txt").write_text("1 2\n3 4\n5 6\n7 8\n")
    import cv2

    cv2.imwrite(str(data / "pcd0000d.tiff"), np.ones((10, 10), np.float32))
    line = _one_line_error(_grasplab("cnn", "stats", str(data)))
    assert "pcd0000d.tiff: size: depth image is 10×10, expected 128×96" in line
    old = tmp_path / "old.pt"
    import torch

    torch.save({"format": "grasplab.cnn_model/0"}, old)
    line = _one_line_error(_grasplab("cnn", "evaluate", str(data), "--model", str(old)))
    assert "old.pt: format: expected 'grasplab.cnn_model/1', got 'grasplab.cnn_model/0'" in line
    line = _one_line_error(_grasplab("cnn", "train", str(data), "--epochs", "0"))
    assert "TrainConfig.epochs" in line


def test_label_writes_the_scene_folders_labeled_rectangles_seeded(tmp_path: Path):
    import shutil

    from app.rect_overlay import labeled_rectangles
    from core.scene_io import static_scenes_dir

    scene = tmp_path / "single_000"
    shutil.copytree(static_scenes_dir() / "single_000", scene)
    args = ("cnn", "label", str(scene), "--trials", "1", "--per-object", "4", "--seed", "3")
    result = _grasplab(*args)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)  # stdout is the JSON only (pybullet's banner goes to stderr)
    assert summary["rectangles"] == 4 == summary["positives"] + summary["negatives"]
    labeled = labeled_rectangles(scene)
    assert labeled is not None
    assert (len(labeled.positives), len(labeled.negatives)) == (summary["positives"], summary["negatives"])
    first = (scene / "cpos.txt").read_text(), (scene / "cneg.txt").read_text()
    elsewhere = tmp_path / "again"
    assert _grasplab(*args, "--out", str(elsewhere)).returncode == 0
    assert ((elsewhere / "cpos.txt").read_text(), (elsewhere / "cneg.txt").read_text()) == first  # seeded
    bad = _grasplab("cnn", "label", str(scene), "--trials", "0")
    assert "cnn label: RectLabelConfig.trials" in _one_line_error(bad)
