"""Configuration of the GPA planners (seed 000 §3): one validated dataclass per stage.

The defaults are the seed's figures where it gives one (cited in the comments) and
our choices elsewhere (marked "ours"); every length is in metres, every angle in
degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from core.grasps import GripperSpec


def _check(owner: object, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = (),
           unit: tuple[str, ...] = (), counts: tuple[str, ...] = ()) -> None:
    """ValueError naming ``Class.field`` for the first value out of its range."""
    cls = type(owner).__name__
    for name in positive:
        value = getattr(owner, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{cls}.{name}: expected a finite number > 0, got {value!r}")
    for name in non_negative:
        value = getattr(owner, name)
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{cls}.{name}: expected a finite number >= 0, got {value!r}")
    for name in unit:
        value = getattr(owner, name)
        if not (math.isfinite(value) and 0 <= value <= 1):
            raise ValueError(f"{cls}.{name}: expected a number in [0, 1], got {value!r}")
    for name in counts:
        value = getattr(owner, name)
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"{cls}.{name}: expected an integer >= 1, got {value!r}")


@dataclass(frozen=True)
class SegmentConfig:
    """How object segments are found (seed 000 §3: SF-mask R-CNN segments; not reproduced).

    Attributes:
        table_tolerance: points closer than this to the table plane are the table (ours).
        min_object_points: a segment with fewer valid points is reported, not planned (ours).
        dbscan_eps: DBSCAN radius when the scene has no segmentation (ours).
        dbscan_min_samples: DBSCAN core count (ours).
        voxel: objects are thinned to one mean point per voxel of this size (ours;
            the seed downsamples, §3.4, §3.6).
        normal_neighbours: k of the k-nearest-neighbour normal estimate (open3d).
    """

    table_tolerance: float = 0.004
    min_object_points: int = 40
    dbscan_eps: float = 0.008
    dbscan_min_samples: int = 8
    voxel: float = 0.002
    normal_neighbours: int = 30

    def __post_init__(self) -> None:
        _check(self, positive=("table_tolerance", "dbscan_eps", "voxel"),
               counts=("min_object_points", "dbscan_min_samples", "normal_neighbours"))


@dataclass(frozen=True)
class OrderConfig:
    """Picking order (§3.1): ``g = (h + 1) c e v``.

    Attributes:
        height_share: the mean height uses the lowest share of the points (§3.1: 90 %).
        continuity_eps: DBSCAN radius of the continuity term (ours).
        continuity_min_samples: DBSCAN core count of the continuity term (ours).
    """

    height_share: float = 0.9
    continuity_eps: float = 0.006
    continuity_min_samples: int = 5

    def __post_init__(self) -> None:
        _check(self, positive=("height_share", "continuity_eps"), counts=("continuity_min_samples",))
        if self.height_share > 1:
            raise ValueError(f"OrderConfig.height_share: expected (0, 1], got {self.height_share}")


@dataclass(frozen=True)
class ShapeConfig:
    """Sphericity and roundness (§3.2) and the round-object decision.

    Attributes:
        normal_bins: histogram intervals per axis over [-1, 1] (§3.2: 200).
        min_sphericity: rho at or above this, together with the roundness, means round (ours,
            set between a box top and a ball on the shipped camera).
        min_roundness: phi = 4 pi A / P^2 at or above this means round (ours; a square is 0.785).
        max_irregularity: objects whose large flat faces cover at least ``1 - this`` of
            their points take the Cluster planner, others BBox (ours).
        large_face_share: a face is large when it holds this share of the object's points (ours).
    """

    normal_bins: int = 200
    min_sphericity: float = 0.45
    min_roundness: float = 0.88
    max_irregularity: float = 0.5
    large_face_share: float = 0.15

    def __post_init__(self) -> None:
        _check(self, unit=("min_sphericity", "min_roundness", "max_irregularity", "large_face_share"),
               counts=("normal_bins",))


@dataclass(frozen=True)
class SurfaceConfig:
    """Surfaces (§3.3, §3.5): DBSCAN on xyz + normals x scalar, DBSCAN on xyz, RANSAC planes.

    Attributes:
        normal_scale: the "large scalar" the normals are multiplied by, m (ours:
            an eps of 6 mm then joins normals about 11 degrees apart).
        eps: DBSCAN radius of both passes, m (ours).
        min_samples: DBSCAN core count (ours).
        min_points: smaller surfaces are dropped (ours).
        ransac_distance: RANSAC inlier distance, m (ours).
        ransac_iterations: RANSAC iterations (ours).
    """

    normal_scale: float = 0.03
    eps: float = 0.006
    min_samples: int = 6
    min_points: int = 25
    ransac_distance: float = 0.002
    ransac_iterations: int = 200

    def __post_init__(self) -> None:
        _check(self, positive=("normal_scale", "eps", "ransac_distance"),
               counts=("min_samples", "min_points", "ransac_iterations"))


@dataclass(frozen=True)
class SuctionConfig:
    """Suction cup planner SC (§3.3).

    Attributes:
        cup_radius: suction cup radius, m (GripperSpec default: a 20 mm cup).
        grid: mask resolution, m (§3.3: 1 mm per pixel); raised to the cloud's
            point spacing when the cloud is sparser, so the mask has no sampling holes (ours).
        opening_kernel: morphological opening kernel side, px (§3.3: 3x3).
        skeleton_step: skeleton points are taken this far apart, m (ours).
        cup_coverage: share of the cup disc that must lie on the mask (§3.3: the AND
            of disc and mask; ours 0.97 for single-pixel noise).
        max_spread: the irregularity filter: the surface under the cup's centre and rim may
            stray from a plane by at most this, m (ours; ``suction.seal_spread``, what the
            simulated seal checks at 2 mm: five sector means read a dome at half its rim
            sagitta, and cups the simulator found 2.2 mm off flat passed at 1.1 mm).
        max_tilt: largest angle between the approach and world -z, deg (ours: the
            camera and the arm both work from above).
    """

    cup_radius: float = 0.010
    grid: float = 0.001
    opening_kernel: int = 3
    skeleton_step: float = 0.005
    cup_coverage: float = 0.97
    max_spread: float = 0.0015
    max_tilt: float = 60.0

    def __post_init__(self) -> None:
        _check(self, positive=("cup_radius", "grid", "skeleton_step", "max_spread", "max_tilt"),
               unit=("cup_coverage",), counts=("opening_kernel",))


@dataclass(frozen=True)
class ThreeFingerConfig:
    """Fast three fingers FTF (§3.4) for the project's hand (sim/assets/three_finger_hand.urdf).

    Attributes:
        ring_spacing: circles on the cylinder wall every this height, m (ours).
        slice_angle: angular slices of each circle, deg (ours).
        finger_reach: deepest grip below the object's vertex, m (the hand's finger length).
        max_diameter: widest contact circle the open hand fits around, m (the hand's opening).
        min_contact_height: contacts at least this far above the table, m: the project hand's
            fingertips swing down as the fingers close from open to straight, to 15 mm below the
            contacts (palm 20 mm + links 50 + 40 mm - TCP 95 mm, three_finger_hand.urdf), plus 5 mm
            clearance (12 mm jammed the tips on the table: the fingers never closed).
        outlier_neighbours: statistical outlier removal neighbours (§3.4 "filtered").
        outlier_std: statistical outlier removal std ratio.
    """

    ring_spacing: float = 0.005
    slice_angle: float = 15.0
    finger_reach: float = 0.065
    max_diameter: float = 0.11
    min_contact_height: float = 0.020
    outlier_neighbours: int = 16
    outlier_std: float = 2.5

    def __post_init__(self) -> None:
        _check(self, positive=("ring_spacing", "slice_angle", "finger_reach", "max_diameter",
                               "outlier_std"), non_negative=("min_contact_height",),
               counts=("outlier_neighbours",))


@dataclass(frozen=True)
class TwoFingerConfig:
    """Cluster (§3.5) and BBox (§3.6) two-finger planners.

    Attributes:
        wall_height: height of the abstract vertical walls, m (§3.5: predefined; ours).
        alpha_ratio: shapely ``concave_hull`` ratio, the alpha shape's tightness (ours).
        join_distance: surface contours closer than this are joined, m (ours).
        simplify: contour simplification tolerance, m (ours).
        max_parallel_angle: quasi-parallel walls, deg (§3.5: 0-15 and 165-180).
        bbox_depth_factor: ``lower_z = upper_z - factor (max upper_z - CoG_z)`` (§3.6: 1.8).
        min_grip_height: a contact at least this far above the table, m (ours).
        opening_margin: the fingers open this much wider than the walls a side, m (ours:
            the walls come from the visible points; an opening of exactly the walls'
            distance lands the fingertips on the object's top edges).
    """

    wall_height: float = 0.015
    alpha_ratio: float = 0.3
    join_distance: float = 0.004
    simplify: float = 0.002
    max_parallel_angle: float = 15.0
    bbox_depth_factor: float = 1.8
    min_grip_height: float = 0.012
    opening_margin: float = 0.008

    def __post_init__(self) -> None:
        _check(self, positive=("wall_height", "join_distance", "simplify", "max_parallel_angle",
                               "bbox_depth_factor"), unit=("alpha_ratio",),
               non_negative=("min_grip_height", "opening_margin"))


@dataclass(frozen=True)
class CollisionConfig:
    """The collision validation after each method (§3): gripper volumes vs other objects' points.

    Attributes:
        margin: clearance around each gripper volume, m (ours).
        approach_length: how far back along the approach the volume reaches, m (ours).
        max_points: a candidate collides when more points than this fall inside (ours: noise).
        surface_clearance: the cup's volume starts this far back from the face, m (ours:
            three times the sensor noise left after voxel averaging).
    """

    margin: float = 0.003
    surface_clearance: float = 0.005
    approach_length: float = 0.12
    max_points: int = 3

    def __post_init__(self) -> None:
        _check(self, positive=("approach_length",), non_negative=("margin", "surface_clearance"))
        if not (isinstance(self.max_points, int) and self.max_points >= 0):
            raise ValueError(f"CollisionConfig.max_points: expected an integer >= 0, got {self.max_points!r}")


@dataclass(frozen=True)
class GPAConfig:
    """Everything the GPA planners depend on.

    Attributes:
        two_finger: the two-finger gripper (the simulated Panda hand, 0-80 mm).
        min_quality: a mode whose best candidate's quality is below this falls to the next (ours).
        max_candidates_per_object: the best this many candidates of each object are kept (ours).
    """

    segments: SegmentConfig = field(default_factory=SegmentConfig)
    order: OrderConfig = field(default_factory=OrderConfig)
    shape: ShapeConfig = field(default_factory=ShapeConfig)
    surfaces: SurfaceConfig = field(default_factory=SurfaceConfig)
    suction: SuctionConfig = field(default_factory=SuctionConfig)
    three_finger: ThreeFingerConfig = field(default_factory=ThreeFingerConfig)
    two_finger_planner: TwoFingerConfig = field(default_factory=TwoFingerConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    two_finger: GripperSpec = field(default_factory=GripperSpec.panda)
    min_quality: float = 0.25
    max_candidates_per_object: int = 64

    def __post_init__(self) -> None:
        _check(self, unit=("min_quality",), counts=("max_candidates_per_object",))
        if self.two_finger.kind != "two_finger":
            raise ValueError(f"GPAConfig.two_finger: expected a two_finger GripperSpec, got {self.two_finger.kind!r}")
