"""The rectangle metric on a data set's held-out splits, beside two baselines (issue 16 §3).

For each image with at least one positive rectangle (an image without any has no
correct answer, and the real Cornell set has none such), the top-1 rectangle of a
method is correct when it matches a positive by the Cornell metric
(:func:`core.cnn.rectangles.rectangle_matches`). Methods:

- ``cnn``: the network's first rectangle;
- ``random_on_mask``: a rectangle centred on a random pixel of the objects' mask at
  a uniform angle, width and height drawn like the generator's unguided ones
  (:class:`core.cnn.sampling.SamplingConfig`); the mask is the pixels more than
  ``MASK_HEIGHT`` above the table (needs the generator's meta: camera and table);
- ``edge_pairs``: the edge-pair planner's top-1 grasp (seed 001, the project's
  planner, heuristic score; prefilter-OK candidates first) drawn as a rectangle
  (:func:`core.cnn.mapping.grasps_to_rectangles`): its closing axis with the grasp's
  opening as the width and the Panda finger's width as the height, laid on the
  contacts' height and projected.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.cnn.dataset import SPLITS, RectangleDataset
from core.cnn.mapping import grasps_to_rectangles
from core.cnn.rectangles import Rectangles, rectangle_matches
from core.cnn.sampling import SamplingConfig
from core.grasps import PANDA_FINGER_WIDTH
from core.scene import Scene

MASK_HEIGHT = 0.005  # m above the table: an object pixel for the random baseline
BASELINES = ("random_on_mask", "edge_pairs")


def scene_of(folder: str | Path, stem: str) -> Scene | None:
    """The Scene of a generated image (Cornell files + meta: camera, table); None without meta."""
    from core.cnn.cornell import read_image

    folder = Path(folder)
    meta_path = folder / f"{stem}meta.json"
    if not meta_path.is_file():
        return None
    meta = json.loads(meta_path.read_text())
    image = read_image(folder, stem)
    return Scene(
        name=str(meta["scene"]), rgb=image.rgb, depth=image.depth, K=np.asarray(meta["K"]),
        T_world_cam=np.asarray(meta["T_world_cam"]), table_z=float(meta["table_z"]),
    )


def object_mask(scene: Scene) -> npt.NDArray[np.bool_]:
    """(H, W) pixels whose world point is more than ``MASK_HEIGHT`` above the table."""
    points, pixels = scene.points_world(with_pixels=True)
    mask = np.zeros(scene.shape, dtype=bool)
    above = points[:, 2] > scene.table_z + MASK_HEIGHT
    mask[pixels[above, 0], pixels[above, 1]] = True
    return mask


def random_on_mask(mask: npt.NDArray[np.bool_], rng: np.random.Generator, config: SamplingConfig | None = None) -> Rectangles:
    """One random rectangle centred on ``mask`` (the baseline); empty if the mask is empty."""
    config = config or SamplingConfig()
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return Rectangles.empty()
    i = int(rng.integers(rows.size))
    return Rectangles(
        np.array([[cols[i], rows[i]]], dtype=np.float64),
        np.array([rng.uniform(-np.pi / 2, np.pi / 2)]),
        np.array([rng.uniform(*config.random_width_px)]),
        np.array([rng.uniform(*config.height_px)]),
    )


def edge_pair_rectangle(scene: Scene, seed: int = 0) -> Rectangles:
    """The edge-pair planner's top-1 grasp as an image rectangle (see the module docstring)."""
    from core.grasps import Prefilter
    from core.planners import get_planner

    grasps = get_planner("edge_pairs").plan(scene, seed=seed)
    if not len(grasps):
        return Rectangles.empty()
    order = grasps.order()
    ok = grasps.prefilter[order] == Prefilter.OK
    best = int(np.concatenate([order[ok], order[~ok]])[0])
    plane = float(np.mean(grasps.contacts_world[best][:, 2]))
    return grasps_to_rectangles(
        scene, grasps.T_world_grasp[best][None], [grasps.width[best]], [PANDA_FINGER_WIDTH], [plane]
    )


def rectangle_report(data: RectangleDataset, model: Any | None, seed: int = 0,
                     splits: tuple[str, ...] = ("test_image", "test_object"),
                     baselines: bool = True) -> dict[str, Any]:
    """Top-1 rectangle-metric accuracy per split and method (JSON-ready).

    Args:
        data: the data set.
        model: a loaded network (``core.cnn.model_io.LoadedModel``), or None for the baselines only.
        seed: seeds the random baseline (per image: ``default_rng([seed, i])``).
        splits: which splits to report.
        baselines: also score the two baselines (needs the generator's meta files).
    """
    report: dict[str, Any] = {"folder": data.folder, "splits": {}}
    for split in splits:
        if split not in SPLITS:
            raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
        idx = [int(i) for i in data.indices(split) if len(data.positives[i])]
        methods: dict[str, list[bool]] = {"cnn": []}
        if baselines:
            methods.update({name: [] for name in BASELINES})
        if model is not None and idx:
            from core.cnn.inference import predict

            for i, (rects, _) in zip(idx, predict(model, data.inputs[idx])):
                methods["cnn"].append(bool(rectangle_matches(rects.subset([0]), data.positives[i])[0]))
        for i in idx if baselines else []:
            scene = scene_of(data.folder, str(data.stems[i]))
            if scene is None:
                continue
            truth = data.windows[i].to_image(data.positives[i])
            for name, rect in (
                ("random_on_mask", random_on_mask(object_mask(scene), np.random.default_rng([seed, i]))),
                ("edge_pairs", edge_pair_rectangle(scene, seed)),
            ):
                methods[name].append(bool(len(rect)) and bool(rectangle_matches(rect, truth)[0]))
        report["splits"][split] = {
            "images_with_positives": len(idx),
            **{
                name: {"correct": int(sum(hits)), "images": len(hits),
                       "accuracy": round(float(np.mean(hits)), 4) if hits else None}
                for name, hits in methods.items()
            },
        }
    return report
