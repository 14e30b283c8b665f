"""The CNN's data set: Cornell-format images with their rectangles, as network inputs, and its splits.

A data set is a Cornell folder (:mod:`core.cnn.cornell`): the generated one of
``grasplab cnn generate`` (with a ``pcdNNNNmeta.json`` per image naming its scene and
objects) or the real Cornell set. Every image is assigned to one split by a pure
function of its names, so the split is the same on every run and for every model:

- ``test_object`` (*object-wise*): the image shows an object whose name is held out
  (``crc32(urdf) % 10 == 0``, about a tenth of the catalogue); none of these objects
  is in training;
- ``test_image`` (*image-wise*): of the other images, those whose scene is held out
  (``crc32(scene) % 10 == 0``); held out by scene, so no view of a training scene;
- ``train``: the rest.

Images of the real Cornell set carry no object names here, so there each image is
its own object and only the image-wise split is meaningful.
"""

from __future__ import annotations

import json
import os
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core.cnn.cornell import CornellFormatError, list_images, read_image
from core.cnn.preprocess import InputConfig, Window, rgd_input
from core.cnn.rectangles import Rectangles

SPLITS = ("train", "test_image", "test_object")
HELD_OUT_MODULUS = 10  # one in ten objects / scenes is held out
META_SUFFIX = "meta.json"


def split_of(scene: str, objects: tuple[str, ...]) -> str:
    """The split of an image of ``scene`` showing ``objects`` (see the module docstring)."""
    if any(zlib.crc32(name.encode()) % HELD_OUT_MODULUS == 0 for name in objects):
        return "test_object"
    if zlib.crc32(scene.encode()) % HELD_OUT_MODULUS == 0:
        return "test_image"
    return "train"


@dataclass(frozen=True, eq=False)
class RectangleDataset:
    """M images as network inputs with their rectangles in input pixels.

    Attributes:
        folder: where it was read from.
        stems: (M,) Cornell stems.
        scenes: (M,) scene names (the stem for the real Cornell set).
        objects: per image, the object names it shows.
        inputs: (M, 3, S, S) float32 RG-D inputs.
        windows: per image, the image window of its input.
        positives: per image, positive rectangles, input px.
        negatives: per image, negative rectangles, input px.
        splits: (M,) split names (``SPLITS``).
        config: the input settings.
    """

    folder: str
    stems: npt.NDArray[np.str_]
    scenes: npt.NDArray[np.str_]
    objects: tuple[tuple[str, ...], ...]
    inputs: npt.NDArray[np.float32]
    windows: tuple[Window, ...]
    positives: tuple[Rectangles, ...]
    negatives: tuple[Rectangles, ...]
    splits: npt.NDArray[np.str_]
    config: InputConfig = field(default_factory=InputConfig)

    def __len__(self) -> int:
        return int(self.stems.shape[0])

    def indices(self, split: str) -> npt.NDArray[np.intp]:
        """(k,) indices of the images in ``split``."""
        if split not in SPLITS:
            raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
        return np.flatnonzero(self.splits == split)

    def counts(self) -> dict[str, dict[str, int]]:
        """Per split: images, scenes, positive and negative rectangles."""
        out = {}
        for split in SPLITS:
            idx = self.indices(split)
            out[split] = {
                "images": len(idx),
                "scenes": len(set(self.scenes[idx].tolist())),
                "positives": int(sum(len(self.positives[i]) for i in idx)),
                "negatives": int(sum(len(self.negatives[i]) for i in idx)),
            }
        return out


def _meta(folder: Path, stem: str) -> tuple[str, tuple[str, ...]]:
    path = folder / f"{stem}{META_SUFFIX}"
    if not path.is_file():
        return stem, (stem,)
    try:
        meta = json.loads(path.read_text())
        return str(meta["scene"]), tuple(str(o["urdf"]) for o in meta["objects"])
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise CornellFormatError(str(path), "scene/objects", f"expected the generator's meta JSON ({exc})") from None


def load_dataset(
    folder: str | os.PathLike[str], config: InputConfig | None = None, limit: int | None = None,
    stems: Sequence[str] | None = None,
) -> RectangleDataset:
    """Read a Cornell folder into network inputs (see the module docstring).

    Args:
        folder: the Cornell folder.
        config: the input settings.
        limit: read only the first ``limit`` images (sorted by stem).
        stems: read only these images (e.g. the ones a build generated); None = all.

    Raises:
        CornellFormatError: an empty folder, or a broken file (named with its line).
    """
    config = config or InputConfig()
    folder = Path(folder)
    found = list_images(folder)
    if stems is not None:
        missing = sorted(set(stems) - set(found))
        if missing:
            raise CornellFormatError(str(folder / f"{missing[0]}r.png"), "image", "missing")
        found = [stem for stem in found if stem in set(stems)]
    stems = found
    if limit is not None:
        stems = stems[:limit]
    if not stems:
        raise CornellFormatError(str(folder), "images", "no pcdNNNNr.png images found")
    inputs, windows, positives, negatives, scenes, objects = [], [], [], [], [], []
    for stem in stems:
        image = read_image(folder, stem)
        x, window = rgd_input(image.rgb, image.depth, config)
        inputs.append(x)
        windows.append(window)
        positives.append(window.to_input(image.positives))
        negatives.append(window.to_input(image.negatives))
        scene, names = _meta(folder, stem)
        scenes.append(scene)
        objects.append(names)
    splits = [split_of(s, o) for s, o in zip(scenes, objects)]
    return RectangleDataset(
        folder=str(folder),
        stems=np.array(stems),
        scenes=np.array(scenes),
        objects=tuple(objects),
        inputs=np.stack(inputs),
        windows=tuple(windows),
        positives=tuple(positives),
        negatives=tuple(negatives),
        splits=np.array(splits),
        config=config,
    )
