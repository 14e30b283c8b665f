"""Per-scene precomputation shared by all pairs: images, gradients, point cloud and KD-tree.

Everything here is computed once per scene (``prepare_context``) or once per
contact pixel (``contact_table``), never once per pair: the angle-feature peaks of
a contact do not depend on its partner, only the angle to the contact line does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from core.features.angle import IMAGES, OPERATORS, Gradient, image_gradients, patch_peaks
from core.features.config import FeatureConfig
from core.scene import Scene, cam_to_world, pixels_to_cam

# Measured on a 640x480 cloud (benchmarks/bench_features.py): leaves of 256 points
# make the batched sphere counts about twice as fast as scipy's default of 16, and 64
# about 12 % faster again (30,000 sphere counts on pile_000, packed_001 and single_002,
# issue 11). The leaf size changes the work, never the counts.
TREE_LEAFSIZE = 64
# ITU-R BT.601 luma weights for the intensity image.
LUMA_WEIGHTS = (0.299, 0.587, 0.114)


def intensity_image(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.float64]:
    """(H, W, 3) uint8 RGB -> (H, W) float64 grey levels in 0-255."""
    r, g, b = LUMA_WEIGHTS
    return r * rgb[..., 0].astype(np.float64) + g * rgb[..., 1] + b * rgb[..., 2]


def cloud_world(
    depth: npt.NDArray[np.float64], K: npt.NDArray[np.float64], T_world_cam: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """(M, 3) world points of the valid pixels of a (H, W) depth map, row-major order."""
    rows, cols = np.nonzero(np.isfinite(depth))
    uv = np.stack([cols, rows], axis=1).astype(np.float64)
    return cam_to_world(pixels_to_cam(uv, depth[rows, cols], K), T_world_cam)


def fill_far(depth: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
    """Replace invalid (NaN) depth by the farthest valid depth, as the seed's far-side fill does."""
    depth = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(depth)
    far = float(depth[valid].max()) if valid.any() else 0.0
    return np.where(valid, depth, far)


@dataclass(frozen=True, eq=False)
class FeatureContext:
    """One scene, prepared for feature extraction.

    Attributes:
        depth: (H, W) float64 filtered depth, m; NaN = invalid.
        depth_filled: (H, W) float64 ``depth`` with invalid pixels set to the farthest
            valid depth; used for gradients and line profiles.
        intensity: (H, W) float64 grey levels 0-255.
        gradients: {(image, operator): Gradient} for images ``depth``/``intensity`` and
            operators ``sobel``/``prewitt``/``roberts``, each (H, W) gx (along u) and gy
            (along v).
        cloud: (M, 3) float64 world points of all valid filtered-depth pixels.
        tree: KD-tree over ``cloud``.
        K: (3, 3) intrinsics. T_world_cam: (4, 4) camera pose.
        table_z: table height, m. robot_origin, camera_origin: (3,) world points, m.
        config: the FeatureConfig used.
    """

    depth: npt.NDArray[np.float64]
    depth_filled: npt.NDArray[np.float64]
    intensity: npt.NDArray[np.float64]
    gradients: dict[tuple[str, str], Gradient]
    cloud: npt.NDArray[np.float64]
    tree: cKDTree
    K: npt.NDArray[np.float64]
    T_world_cam: npt.NDArray[np.float64]
    table_z: float
    robot_origin: npt.NDArray[np.float64]
    camera_origin: npt.NDArray[np.float64]
    config: FeatureConfig

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W)."""
        return self.depth.shape  # type: ignore[return-value]

    def image(self, name: str) -> npt.NDArray[np.float64]:
        """The image the angle and line features of ``name`` (depth|intensity) read."""
        return self.depth_filled if name == "depth" else self.intensity


def prepare_context(
    scene: Scene, depth: npt.NDArray[np.floating] | None = None, config: FeatureConfig | None = None
) -> FeatureContext:
    """Precompute images, gradients and the KD-tree of one scene.

    Args:
        scene: the scene.
        depth: (H, W) filtered depth in metres (NaN = invalid); ``scene.depth`` if None.
        config: feature parameters.
    """
    config = config or FeatureConfig()
    depth = np.asarray(scene.depth if depth is None else depth, dtype=np.float64)
    depth = np.where(depth > 0, depth, np.nan)
    depth_filled = fill_far(depth)
    intensity = intensity_image(scene.rgb)
    gradients = {}
    for image_name, image in (("depth", depth_filled), ("intensity", intensity)):
        for operator, gradient in image_gradients(image).items():
            gradients[(image_name, operator)] = gradient
    cloud = cloud_world(depth, scene.K, scene.T_world_cam)
    tree = cKDTree(cloud, leafsize=TREE_LEAFSIZE, balanced_tree=False, compact_nodes=False)
    return FeatureContext(
        depth=depth,
        depth_filled=depth_filled,
        intensity=intensity,
        gradients=gradients,
        cloud=cloud,
        tree=tree,
        K=scene.K,
        T_world_cam=scene.T_world_cam,
        table_z=scene.table_z,
        robot_origin=scene.T_world_robot[:3, 3].copy(),
        camera_origin=scene.T_world_cam[:3, 3].copy(),
        config=config,
    )


@dataclass(frozen=True, eq=False)
class ContactTable:
    """Per-contact-pixel data that does not depend on the partner contact.

    Attributes:
        px: (P, 2) int pixels (u = column, v = row).
        xyz: (P, 3) float64 world points, m (NaN where the depth is invalid).
        peaks: (2, 3, P, 2) float64 histogram peak angles, deg in [0, 360), NaN where a
            peak does not exist; axes are image (IMAGES), operator (OPERATORS),
            contact, peak.
    """

    px: npt.NDArray[np.int64]
    xyz: npt.NDArray[np.float64]
    peaks: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.px.shape[0])


def pixels_world(context: FeatureContext, px: npt.NDArray[np.integer]) -> npt.NDArray[np.float64]:
    """(P, 2) int pixels (u, v) -> (P, 3) world points from the filtered depth (NaN if invalid)."""
    z = context.depth[px[:, 1], px[:, 0]]
    return cam_to_world(pixels_to_cam(px.astype(np.float64), z, context.K), context.T_world_cam)


def contact_table(context: FeatureContext, px: npt.ArrayLike) -> ContactTable:
    """World points and angle-histogram peaks of each contact pixel, computed once."""
    px = np.asarray(px, dtype=np.int64).reshape(-1, 2)
    config = context.config
    peaks = np.full((len(IMAGES), len(OPERATORS), px.shape[0], 2), np.nan)
    for a, image_name in enumerate(IMAGES):
        for b, operator in enumerate(OPERATORS):
            peaks[a, b] = patch_peaks(context.gradients[(image_name, operator)], px, config)
    return ContactTable(px=px, xyz=pixels_world(context, px), peaks=peaks)
