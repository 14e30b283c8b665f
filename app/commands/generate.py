"""`grasplab generate OUT_DIR`: synthetic scene folders from pybullet (sim.scenegen).

Scene ``i`` of a batch is named ``<kind>_<start_index + i:03d>`` and depends only on
(options, seed, start_index + i), so ``--start-index 2 --count 1`` reproduces the
third scene of a ``--count 3`` batch. Progress goes to stderr; the written folders
are printed to stdout, one per line.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Literal

from tyro.conf import Positional, arg

from sim.scenegen import CameraConfig

_CAMERA = CameraConfig()


def generate(
    out_dir: Positional[Annotated[Path, arg(metavar="OUT_DIR")]],
    kind: Literal["single", "packed", "pile"] = "pile",
    count: int = 1,
    seed: int = 0,
    start_index: int = 0,
    noise: bool = True,
    elevation: float = _CAMERA.elevation_deg,
    azimuth: float = _CAMERA.azimuth_deg,
    distance: float = _CAMERA.distance,
    target: tuple[float, float, float] | None = None,
    fov: float = _CAMERA.fov_y_deg,
    focal: float | None = None,
    table_z: float = 0.0,
    captures: int = 0,
) -> int:
    """Generate scene folders (FORMATS.md) of objects settled on a table.

    Args:
        out_dir: Folder that receives one sub-folder per scene.
        kind: single (one object), packed (3-6 apart) or pile (4-8 dropped together).
        count: Number of scenes.
        seed: Base seed; the same seed gives the same files.
        start_index: Index of the first scene (names and seeds follow it).
        noise: Apply the stereo sensor-noise model to the depth (--no-noise: clean depth).
        elevation: Camera elevation above the table, degrees.
        azimuth: Camera direction from the target, degrees from world +x towards +y.
        distance: Camera distance from the target, metres.
        target: Point the camera looks at (x y z, metres); default the workspace centre.
        fov: Vertical field of view, degrees.
        focal: Focal length in pixels (overrides --fov).
        table_z: Table height, metres.
        captures: Also write this many depth captures (depth_0.png ...), each with its own sensor noise (seed 003 §4.3).
    """
    from dataclasses import replace

    from tqdm import tqdm

    from core.scene_io import save_scene
    from sim.scenegen import SceneGenConfig, generate_scene

    if count < 1:
        raise ValueError(f"--count: expected at least 1, got {count}")
    if captures < 0:
        raise ValueError(f"--captures: expected >= 0, got {captures}")
    if start_index < 0:
        raise ValueError(f"--start-index: expected >= 0, got {start_index}")
    camera = CameraConfig(
        fov_y_deg=fov,
        focal_px=focal,
        distance=distance,
        elevation_deg=elevation,
        azimuth_deg=azimuth,
        target=target,
    )
    config = SceneGenConfig(kind=kind, table_z=table_z, camera=camera)
    if not noise:
        config = replace(config, noise=None)
    written = []
    for index in tqdm(range(start_index, start_index + count), desc=f"generate {kind}", file=sys.stderr):
        scene = generate_scene(config, seed=seed, index=index)
        written.append(save_scene(scene, out_dir / scene.name))
        if captures > 0:
            from core.captures import save_captures
            from sim.captures import render_captures

            save_captures(written[-1], render_captures(scene, captures, config.noise, seed=index), scene.depth_scale)
    for folder in written:
        print(folder)
    return 0
