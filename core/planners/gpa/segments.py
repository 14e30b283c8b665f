"""Object segments of a scene (seed 000 §3): the scene's segmentation, else DBSCAN.

The seed segments the stack with an SF-mask R-CNN; that network is not reproduced.
A scene with a segmentation image uses it; otherwise the non-table points are
clustered with scikit-learn's DBSCAN. Each segment is thinned to a voxel grid and
gets open3d normals oriented towards the camera.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from core.planners.gpa.config import SegmentConfig
from core.scene import Scene


@dataclass(frozen=True, eq=False)
class ObjectSegment:
    """One object's points.

    Attributes:
        id: segmentation id (> 0), or the DBSCAN cluster number + 1.
        points: (N, 3) float64 world points, voxel-thinned, m.
        normals: (N, 3) float64 unit normals, pointing towards the camera.
        n_pixels: valid pixels of the segment before thinning (the volume term of §3.1).
        reason: "" when the segment can be planned, else why not (too few points).
    """

    id: int
    points: npt.NDArray[np.float64]
    normals: npt.NDArray[np.float64]
    n_pixels: int
    reason: str = ""

    @cached_property
    def centroid(self) -> npt.NDArray[np.float64]:
        """(3,) the object's estimated CoG, m: the area centroid of the convex hull of the points
        projected onto the table, at the mean height of the points.

        The seed takes the geometric centre of the cloud. A camera looking down at 55 degrees
        sees the top and the near side of an object, so that centre leans towards the camera
        (7 mm on a 5 cm cube); the near side projects onto the footprint's edge, so the hull of
        the projection is the footprint and its centroid lies over the true centre (ours).
        """
        from core.planners.gpa.shape import hull_centroid

        centre = self.points.mean(axis=0)
        xy = hull_centroid(self.points[:, :2])
        if xy is not None:
            centre[:2] = xy
        return centre


@dataclass(frozen=True, eq=False)
class SceneSegments:
    """All segments of a scene and the non-table points they came from.

    Attributes:
        objects: the segments, by id.
        scene_points: (P, 3) every non-table point (thinned), m, for surroundings and collisions.
        scene_owner: (P,) int segment id of each scene point (0 = no segment).
        source: "segmentation" or "dbscan".
    """

    objects: tuple[ObjectSegment, ...]
    scene_points: npt.NDArray[np.float64]
    scene_owner: npt.NDArray[np.int64]
    source: str


def estimate_normals(
    points: npt.NDArray[np.float64], camera: npt.NDArray[np.float64], neighbours: int
) -> npt.NDArray[np.float64]:
    """(N, 3) open3d k-NN normals of (N, 3) points, flipped to face the (3,) camera position."""
    import open3d as o3d

    if len(points) < 3:
        return np.tile([0.0, 0.0, 1.0], (len(points), 1))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(min(neighbours, len(points))))
    normals = np.asarray(cloud.normals).copy()
    flip = np.einsum("ij,ij->i", normals, camera - points) < 0
    normals[flip] *= -1.0
    return normals


def scene_segments(scene: Scene, config: SegmentConfig | None = None) -> SceneSegments:
    """The object segments of ``scene`` (segmentation ids, else DBSCAN clusters of non-table points)."""
    from sklearn.cluster import DBSCAN

    config = config or SegmentConfig()
    points, pixels = scene.points_world(with_pixels=True)
    above = points[:, 2] > scene.table_z + config.table_tolerance
    points, pixels = points[above], pixels[above]
    cells = np.floor(points / config.voxel).astype(np.int64)
    if len(points):
        _, first, inverse = np.unique(cells, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
    else:
        first, inverse = np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    if scene.segmentation is not None:
        owner = scene.segmentation[pixels[:, 0], pixels[:, 1]].astype(np.int64)
        source = "segmentation"
    else:
        cell_label = np.full(len(first), -1, dtype=np.int64)
        if len(first) >= config.dbscan_min_samples:
            cell_label = DBSCAN(eps=config.dbscan_eps, min_samples=config.dbscan_min_samples).fit_predict(
                points[first]
            )
        owner = cell_label[inverse] + 1  # every point takes its voxel's cluster; noise -> 0
        source = "dbscan"
    # one point per voxel: the mean of its points (averaging thins the sensor noise)
    counts = np.bincount(inverse, minlength=len(first)).astype(np.float64)
    scene_points = np.stack(
        [np.bincount(inverse, weights=points[:, axis], minlength=len(first)) / counts for axis in range(3)], axis=1
    ) if len(first) else np.zeros((0, 3))
    scene_owner = owner[first]
    camera = scene.T_world_cam[:3, 3]
    objects = []
    for object_id in np.unique(owner[owner > 0]):
        n_pixels = int(np.count_nonzero(owner == object_id))
        own = scene_points[scene_owner == object_id]
        if len(own) < config.min_object_points:
            reason = f"only {len(own)} points (fewer than {config.min_object_points})"
            objects.append(ObjectSegment(int(object_id), own, np.zeros_like(own), n_pixels, reason))
            continue
        normals = estimate_normals(own, camera, config.normal_neighbours)
        objects.append(ObjectSegment(int(object_id), own, normals, n_pixels))
    return SceneSegments(tuple(objects), scene_points, scene_owner, source)
