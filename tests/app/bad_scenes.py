"""The malformed scenes of issue 12 §3, as functions that corrupt a scene folder in place.

Shared by the CLI tests (one line naming file and field) and the server test (a client
opening them leaves the server up and the store as it was).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path


def nest_deeply(folder: Path) -> None:
    data = json.loads((folder / "scene.json").read_text())
    depth = 5000  # far past the interpreter's recursion limit
    text = json.dumps(data)[:-1] + ', "extra": ' + "[" * depth + "]" * depth + "}"
    (folder / "scene.json").write_text(text)


def edit_json(folder: Path, edit: Callable[[dict], object]) -> None:
    data = json.loads((folder / "scene.json").read_text())
    edit(data)
    (folder / "scene.json").write_text(json.dumps(data))


def k_as_strings(folder: Path) -> None:
    edit_json(folder, lambda d: d.update(K=[[str(v) for v in row] for row in d["K"]]))


def zero_depth(folder: Path) -> None:
    import cv2
    import numpy as np

    shape = cv2.imread(str(folder / "depth.png"), cv2.IMREAD_UNCHANGED).shape
    cv2.imwrite(str(folder / "depth.png"), np.zeros(shape, np.uint16))


def missing_urdf(folder: Path) -> None:
    edit_json(folder, lambda d: d["objects"][0].update(urdf="meshes/gone.urdf"))


def missing_pybullet_data_urdf(folder: Path) -> None:
    edit_json(folder, lambda d: d["objects"][0].update(urdf="pybullet_data:no_such_object.urdf"))


# (id, corruption, the one-line error it must give)
BAD_SCENES = [
    ("deep nesting", nest_deeply, "scene.json: file: expected valid JSON (nested too deeply)"),
    ("K strings", k_as_strings, "scene.json: K[0][0]: expected a number, got '{k00}'"),
    ("zero depth", zero_depth, "depth.png: depth: no valid depth"),
    ("missing urdf", missing_urdf, "scene.json: objects[0].urdf: file 'meshes/gone.urdf' does not exist in the scene folder"),
    (
        "missing pybullet_data urdf",
        missing_pybullet_data_urdf,
        "scene.json: objects[0].urdf: file 'no_such_object.urdf' does not exist in pybullet_data",
    ),
]


def expected_error(template: str, folder: Path) -> str:
    """The error text for a corrupted copy of the scene in ``folder`` (K[0][0] as it was written)."""
    k00 = json.loads((folder / "scene.json").read_text())["K"][0][0] if "{k00}" in template else None
    return template.format(k00=k00)
