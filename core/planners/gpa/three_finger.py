"""The fast three-finger planner FTF (seed 000 §3.4).

The object's cloud is filtered (statistical outliers) and its largest DBSCAN cluster
kept. Its vertex (highest point), edges (extent) and centroid reduce the shape to a
2D bounding ellipse of the projected points (``bounding_ellipse``); the ellipse
gives an upright bounding cylinder. Circles on the cylinder wall every ``ring_spacing`` below the widest point
(the first one ``ring_spacing`` below it) are cut into ``slice_angle`` slices; the intersections, joined three at a time 120°
apart, are the candidates. The widest point is the mean height of the points farthest from the
axis (``widest_height``: a ball's equator, the middle of an upright cylinder's wall). Quality: the grip depth d_grip, the distance
from the vertex to the contacts' mean, deeper is better up to the fingers' reach.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.planners.gpa.candidate import Candidate, frame_from_z, mm
from core.planners.gpa.config import ThreeFingerConfig
from core.planners.gpa.reasons import DropLog
from core.planners.gpa.segments import ObjectSegment

MIN_CLUSTER_POINTS = 20  # ours
DOWN = np.array([0.0, 0.0, -1.0])


def _largest_cluster(points: npt.NDArray[np.float64], config: ThreeFingerConfig) -> npt.NDArray[np.float64]:
    import open3d as o3d
    from sklearn.cluster import DBSCAN

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    _, kept = cloud.remove_statistical_outlier(config.outlier_neighbours, config.outlier_std)
    points = points[np.asarray(kept, dtype=np.intp)]
    if len(points) < MIN_CLUSTER_POINTS:
        return points
    labels = DBSCAN(eps=0.008, min_samples=5).fit_predict(points)
    if (labels >= 0).any():
        points = points[labels == np.bincount(labels[labels >= 0]).argmax()]
    return points


def bounding_ellipse(xy: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """Centre (2,), semi-axes (2,) m and angle (rad) of the bounding ellipse of (N, 2) points.

    The seed's bounding ellipse, as OpenCV's minimum enclosing circle (equal semi-axes).
    A camera sees a round object from one side, so its projected points are a full
    half-disc on the camera's side and a flattened one beyond: an ellipse fitted to that
    outline is biased towards the camera, the smallest enclosing circle is not (it is
    exact for a ball), and FTF only takes round objects (phi near 1).
    """
    import cv2

    (cx, cy), radius = cv2.minEnclosingCircle(xy.astype(np.float32))
    return np.array([cx, cy], dtype=np.float64), np.full(2, float(radius)), 0.0


WIDEST_SHARE = 0.97  # points this close to the widest radius make the widest band (ours)


def widest_height(points: npt.NDArray[np.float64], centre: npt.NDArray[np.float64]) -> float:
    """Height of the object's widest point, m: the mean height of the points whose distance from the
    vertical axis through ``centre`` is within ``WIDEST_SHARE`` of the largest.

    A ball's is its equator (the band is the belt around it); an upright box's or cylinder's, the
    middle of its seen wall; a flat object's, where its outline is. (``vertex - radius``, a ball's
    equator, put a flat object's below the table: FTF found no ring on most objects.)
    """
    radial = np.linalg.norm(points[:, :2] - centre, axis=1)
    return float(points[radial >= WIDEST_SHARE * radial.max(), 2].mean())


def three_finger_candidates(
    obj: ObjectSegment, table_z: float, config: ThreeFingerConfig, dropped: DropLog
) -> list[Candidate]:
    """FTF triples on the object's bounding cylinder; an object dropped whole is recorded in ``dropped``."""
    points = _largest_cluster(obj.points, config)
    if len(points) < MIN_CLUSTER_POINTS:
        dropped.drop("too few points after filtering", f"ftf:{obj.id}")
        return []
    vertex = points[points[:, 2].argmax()]
    centre, axes, theta = bounding_ellipse(points[:, :2])
    if 2.0 * axes.max() > config.max_diameter:
        dropped.drop("wider than the open hand", f"ftf:{obj.id}")
        return []
    # a ball's equator is vertex - radius (the camera sees more of its upper half, which lifts the
    # band's mean); a flat object's vertex - radius lies below its lowest ring: then the band's
    ball_z, band_z = vertex[2] - float(axes.mean()), widest_height(points, centre)
    lowest_ring = table_z + config.min_contact_height + config.ring_spacing
    widest_z = max(min(ball_z, band_z) if ball_z >= lowest_ring else band_z, table_z)
    lowest_z = max(table_z + config.min_contact_height, vertex[2] - config.finger_reach)
    top_ring = widest_z - config.ring_spacing  # strictly below the widest point (§3.4)
    if lowest_z > top_ring:
        dropped.drop("no wall below the widest point within the fingers' reach", f"ftf:{obj.id}")
        return []
    heights = np.arange(top_ring, lowest_z - 1e-9, -config.ring_spacing)
    starts = np.radians(np.arange(0.0, 120.0, config.slice_angle))
    c, s = np.cos(theta), np.sin(theta)
    rotation = np.array([[c, -s], [s, c]])
    centroid = obj.centroid
    out = []
    for z in heights:
        for start in starts:
            angles = start + np.radians([0.0, 120.0, 240.0])
            local = np.stack([axes[0] * np.cos(angles - theta), axes[1] * np.sin(angles - theta)], axis=1)
            xy = centre + local @ rotation.T
            contacts = np.column_stack([xy, np.full(3, z)])
            middle = contacts.mean(axis=0)
            depth = float(np.linalg.norm(vertex - middle))
            direction = contacts[0] - middle
            out.append(
                Candidate(
                    key=f"ftf:{obj.id}:{mm(middle)}:{round(np.degrees(start))}",
                    mode="three_finger",
                    T_world_grasp=frame_from_z(DOWN, middle, x_hint=direction),
                    width=float(2.0 * np.linalg.norm(direction)),
                    contacts=contacts,
                    quality=float(np.clip(depth / config.finger_reach, 0.0, 1.0)),
                    metrics={"grip_depth": depth, "d_cog": float(np.linalg.norm(middle - centroid)),
                             "approach_tilt": 0.0},
                )
            )
    return out
