"""K depth captures of one generated scene with independent sensor noise (seed 003 §4.3).

The scene's objects are loaded at their stored poses (no settling, so nothing moves
between captures), the scene's camera renders the clean depth once, and the shipped noise
model (``core.sensor_noise``) is applied K times with independent seeds: capture k uses
``default_rng([seed, k])``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.scene import Scene
from core.sensor_noise import SensorNoiseConfig, apply_sensor_noise
from sim.bullet import connect_direct
from sim.objects import load_object
from sim.scenegen import CameraConfig, SceneGenConfig, add_table, render


def render_clean_depth(scene: Scene) -> npt.NDArray[np.float32]:
    """(H, W) float32 noise-free depth of the scene's objects from its camera, m (NaN: no hit).

    Raises:
        ValueError: the scene lists no objects (there is nothing to render again).
    """
    if not scene.objects:
        raise ValueError(f"scene {scene.name!r}: objects: captures need the scene's objects to render it again")
    height, width = scene.shape
    client = connect_direct()
    try:
        add_table(client, SceneGenConfig(table_z=scene.table_z))
        for obj in scene.objects:
            load_object(client, obj.urdf, obj.scale, obj.T_world_obj)
        _, depth, _ = render(client, scene.K, scene.T_world_cam, CameraConfig(width=width, height=height), shadows=False)
    finally:
        client.disconnect()
    return depth


def noisy_captures(
    clean_depth: npt.ArrayLike, fx: float, count: int, noise: SensorNoiseConfig | None = None, seed: int = 0
) -> npt.NDArray[np.float32]:
    """(count, H, W) float32: the clean depth with ``count`` independent draws of the noise model."""
    if count < 1:
        raise ValueError(f"count: expected at least 1 capture, got {count}")
    noise = SensorNoiseConfig() if noise is None else noise
    return np.stack([apply_sensor_noise(clean_depth, fx, noise, np.random.default_rng([seed, k])) for k in range(count)])


def render_captures(scene: Scene, count: int, noise: SensorNoiseConfig | None = None, seed: int = 0) -> npt.NDArray[np.float32]:
    """(count, H, W) float32 captures of ``scene``, each with its own sensor noise, m."""
    return noisy_captures(render_clean_depth(scene), float(scene.K[0, 0]), count, noise, seed)
