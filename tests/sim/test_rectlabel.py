"""Sim-labeled rectangles (sim.rectlabel): seeded, written as Cornell files that read back, resumable."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from core.cnn.cornell import list_images, read_image
from core.cnn.sampling import SamplingConfig
from sim.rectlabel import RectLabelConfig, generate_dataset, image_stem, label_one_scene

CONFIG = RectLabelConfig(kind="single", count=1, seed=0, trials=1, sampling=SamplingConfig(per_object=6))


def test_labels_are_seeded_and_name_their_reasons():
    image_a, meta_a = label_one_scene(CONFIG, 0)
    image_b, meta_b = label_one_scene(CONFIG, 0)
    assert meta_a["rectangles"] == meta_b["rectangles"]
    np.testing.assert_array_equal(image_a.positives.params(), image_b.positives.params())
    n = len(image_a.positives) + len(image_a.negatives)
    assert n == 6
    rects = meta_a["rectangles"]
    assert sum(rects["positive"]) == len(image_a.positives)
    for fraction, positive, reasons in zip(rects["success_fraction"], rects["positive"], rects["reasons"]):
        assert positive == (fraction == 1.0)
        assert len(reasons) == 1 and (reasons[0] == "success") == positive
    for obj in meta_a["objects"]:  # never the held-out random_urdfs 500-999
        match = re.search(r"random_urdfs/(\d+)/", obj["urdf"])
        assert match is None or int(match.group(1)) < 500
    other, _ = label_one_scene(replace(CONFIG, seed=1), 0)
    assert other.rgb.tobytes() != image_a.rgb.tobytes()


def test_dataset_is_cornell_and_resumes(tmp_path: Path):
    out = tmp_path / "data"
    summary = generate_dataset(out, replace(CONFIG, count=2))
    assert summary["written"] == 2 and summary["skipped"] == 0
    stems = list_images(out)
    assert stems == [image_stem("single", 0), image_stem("single", 1)]
    for stem in stems:
        image = read_image(out, stem)
        meta = json.loads((out / f"{stem}meta.json").read_text())
        assert len(image.positives) == sum(meta["rectangles"]["positive"])
        assert image.depth.shape == image.rgb.shape[:2]
    again = generate_dataset(out, replace(CONFIG, count=2))
    assert again["written"] == 0 and again["skipped"] == 2


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match=r"RectLabelConfig\.kind"):
        RectLabelConfig(kind="heap")
    with pytest.raises(ValueError, match="positive_fraction"):
        RectLabelConfig(positive_fraction=0.0)
