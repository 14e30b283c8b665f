"""Synthetic RGB-D scenes: objects settled on a table in pybullet, seen by a pinhole camera.

Three kinds (issue 2, part 4): ``single`` (one object), ``packed`` (3–6 objects
standing apart) and ``pile`` (4–8 objects dropped into a 20 cm region and
settled). The world is a textured table top at ``table_z`` with the robot base at
the origin (a Panda standing at the table's edge) and the workspace centred 0.5 m
in front of it, at (0.5, 0, table_z).

Camera. ``K`` and ``T_world_cam`` follow the OpenCV convention (x right, y down, z
forward; pixel (u, v) = (column, row), the centre of the top-left pixel is (0, 0)).
The OpenGL view and projection matrices for pybullet are built from them (see
:func:`view_matrix` and :func:`projection_matrix`), and the renderer's nonlinear
depth buffer d ∈ [0, 1] becomes depth along the camera z axis with
z = far·near / (far − (far − near)·d). The default pose is like the thesis's
side-mounted stereo camera (seed 001 §3.1: "a camera on a stand at the side of the
table"): 0.7 m from the workspace centre at 55° elevation.

Objects. ``scene.objects[k]`` has id k + 1 (the segmentation label), a
``pybullet_data:`` URDF reference, its ``globalScaling`` and ``T_world_obj``: the
settled pose of the URDF *base link frame*, i.e. exactly the ``basePosition`` and
``baseOrientation`` that ``loadURDF`` needs to rebuild the body in place
(:func:`sim.objects.load_object`). It is *not* pybullet's
``getBasePositionAndOrientation``, which is the inertial (COM) frame; see
:mod:`sim.objects`.

Determinism: a scene depends only on its config, its seed and its index; the same
inputs give byte-identical files on the same machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core.scene import Scene, SceneObject
from core.sensor_noise import SensorNoiseConfig, apply_sensor_noise
from core.transforms import look_at, make_transform
from sim.bullet import connect_direct, pybullet_data_path
from sim.objects import (
    CatalogueEntry,
    add_settling_friction,
    base_link_pose,
    catalogue,
    collision_vertices,
    load_object,
    random_rotation,
    settle,
)

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

SCENE_KINDS = ("single", "packed", "pile")
GRAVITY = 9.81  # m/s²
OPENCV_TO_OPENGL = np.diag([1.0, -1.0, -1.0, 1.0])  # flips camera y and z

# Table: a wood-textured top (pybullet_data/table/table.png), one texture tile per
# TABLE_TILE metres, centred on the workspace so no seam crosses it.
TABLE_TEXTURE = "table/table.png"
TABLE_HALF_SIZE = 1.5  # m
TABLE_TILE = 2.0  # m
TABLE_THICKNESS = 0.1  # m (collision box below the top)

# Lighting for the tiny renderer (chosen by eye: soft shadows, no glare).
LIGHT_DIRECTION = (0.4, -0.6, 1.0)
LIGHT_AMBIENT = 0.6
LIGHT_DIFFUSE = 0.4
LIGHT_SPECULAR = 0.05

# Physics while settling (generator only; the stored poses are what count).
DROP_CLEARANCE = 0.005  # m between an object's lowest point and what it falls on
PILE_LAYER_GAP = 0.01  # m between stacked drop positions in a pile
SUNK_TOLERANCE = 0.004  # m below the table counts as fallen through
NO_READING = 1.0 - 1e-6  # depth-buffer values at or above this hit nothing
# Where pybullet's tiny renderer samples output pixel (u, v), in pixels from the
# pixel's top-left corner: it rasterises at integer positions of its bottom-up
# framebuffer and flips the rows. Measured (tests/sim/test_scenegen.py checks it): a
# small sphere's silhouette centroid lands on its projection and the table on table_z.
RENDER_SAMPLE_U = 0.0
RENDER_SAMPLE_V = 1.0


@dataclass(frozen=True)
class CameraConfig:
    """A 640×480 pinhole camera aimed at the workspace.

    Attributes:
        width: image width, px.
        height: image height, px.
        fov_y_deg: vertical field of view, degrees (ignored when ``focal_px`` is set).
        focal_px: focal length fx = fy, px, or None to derive it from ``fov_y_deg``.
        distance: camera centre to target, m (seed 001 §3.1 setup: about 0.7 m).
        elevation_deg: angle of the viewing ray above the table plane, degrees.
        azimuth_deg: direction of the camera from the target in the table plane,
            degrees from world +x towards +y (90 = beside the table, to the robot's left).
        target: (3,) world point the camera looks at, or None for the workspace centre.
        near: near clipping distance, m.
        far: far clipping distance, m.
    """

    width: int = 640
    height: int = 480
    fov_y_deg: float = 35.0
    focal_px: float | None = None
    distance: float = 0.7
    elevation_deg: float = 55.0
    azimuth_deg: float = 90.0
    target: tuple[float, float, float] | None = None
    near: float = 0.05
    far: float = 3.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            if getattr(self, name) <= 0:
                raise ValueError(f"CameraConfig.{name}: expected a positive size, got {getattr(self, name)}")
        if not 0 < self.fov_y_deg < 180:
            raise ValueError(f"CameraConfig.fov_y_deg: expected (0, 180), got {self.fov_y_deg}")
        if self.focal_px is not None and not self.focal_px > 0:
            raise ValueError(f"CameraConfig.focal_px: expected > 0, got {self.focal_px}")
        if not self.distance > 0:
            raise ValueError(f"CameraConfig.distance: expected > 0 m, got {self.distance}")
        if not 0 < self.elevation_deg < 90:
            raise ValueError(
                f"CameraConfig.elevation_deg: expected (0, 90) (90 = straight down is degenerate), "
                f"got {self.elevation_deg}"
            )
        if self.target is not None and len(self.target) != 3:
            raise ValueError(f"CameraConfig.target: expected 3 numbers, got {self.target}")
        if not 0 < self.near < self.far:
            raise ValueError(f"CameraConfig.near/far: expected 0 < near < far, got {self.near}, {self.far}")

    def intrinsics(self) -> npt.NDArray[np.float64]:
        """(3, 3) K with fx = fy and the principal point at the image centre."""
        focal = self.focal_px
        if focal is None:
            focal = 0.5 * self.height / math.tan(math.radians(self.fov_y_deg) / 2.0)
        return np.array(
            [
                [focal, 0.0, self.width / 2.0 - 0.5],
                [0.0, focal, self.height / 2.0 - 0.5],
                [0.0, 0.0, 1.0],
            ]
        )

    def pose(self, default_target: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(4, 4) ``T_world_cam`` (OpenCV axes) looking at ``target`` (or ``default_target``)."""
        target = np.asarray(self.target if self.target is not None else default_target, dtype=np.float64)
        elevation = math.radians(self.elevation_deg)
        azimuth = math.radians(self.azimuth_deg)
        direction = np.array(
            [
                math.cos(elevation) * math.cos(azimuth),
                math.cos(elevation) * math.sin(azimuth),
                math.sin(elevation),
            ]
        )
        return look_at(target + self.distance * direction, target)


@dataclass(frozen=True)
class SceneGenConfig:
    """Everything a generated scene depends on, apart from its seed.

    Attributes:
        kind: ``single``, ``packed`` or ``pile``.
        table_z: table height, m.
        workspace_center: (x, y) of the workspace centre, m (robot base at the origin).
        workspace_size: side of the square region objects must end up in, m.
        single_region: side of the square a single object is dropped into, m.
        pile_region: side of the square a pile is dropped into, m (issue 2: 20 cm).
        pile_spread: standard deviation of the pile's drop positions (clipped to the
            region), m; smaller piles up more.
        packed_count: (min, max) objects of a packed scene (issue 2: 3–6).
        pile_count: (min, max) objects of a pile (issue 2: 4–8).
        packed_gap: smallest gap between packed footprints, m.
        placement_tries: random positions tried per packed object.
        named_object_fraction: chance of drawing a named object (duck, mug, ...)
            instead of a random_urdfs one.
        dt: physics step, s (fixed).
        settle_max_steps: step limit while settling.
        min_visible_pixels: each object must cover at least this many pixels.
        max_attempts: scenes re-drawn (same seed stream) until one is valid.
        camera: the camera.
        noise: sensor noise, or None for a noise-free depth map.
        shadows: render shadows.
        robot_base_z_offset: robot base height above the table, m.
    """

    kind: str = "pile"
    table_z: float = 0.0
    workspace_center: tuple[float, float] = (0.5, 0.0)
    workspace_size: float = 0.30
    single_region: float = 0.10
    pile_region: float = 0.20
    pile_spread: float = 0.05
    packed_count: tuple[int, int] = (3, 6)
    pile_count: tuple[int, int] = (4, 8)
    packed_gap: float = 0.01
    placement_tries: int = 200
    named_object_fraction: float = 0.25
    dt: float = 1.0 / 240.0
    settle_max_steps: int = 1200
    min_visible_pixels: int = 60
    max_attempts: int = 25
    camera: CameraConfig = field(default_factory=CameraConfig)
    noise: SensorNoiseConfig | None = field(default_factory=SensorNoiseConfig)
    shadows: bool = True
    robot_base_z_offset: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in SCENE_KINDS:
            raise ValueError(f"SceneGenConfig.kind: expected one of {SCENE_KINDS}, got {self.kind!r}")
        for name in ("workspace_size", "single_region", "pile_region", "pile_spread", "dt"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SceneGenConfig.{name}: expected > 0, got {getattr(self, name)}")
        for name in ("packed_count", "pile_count"):
            low, high = getattr(self, name)
            if not 1 <= low <= high:
                raise ValueError(f"SceneGenConfig.{name}: expected 1 <= min <= max, got {(low, high)}")
        if not 0.0 <= self.named_object_fraction <= 1.0:
            raise ValueError(
                f"SceneGenConfig.named_object_fraction: expected [0, 1], got {self.named_object_fraction}"
            )
        for name in ("settle_max_steps", "max_attempts", "placement_tries"):
            if getattr(self, name) < 1:
                raise ValueError(f"SceneGenConfig.{name}: expected >= 1, got {getattr(self, name)}")
        if not math.isfinite(self.table_z):
            raise ValueError(f"SceneGenConfig.table_z: expected a finite number, got {self.table_z}")

    @property
    def workspace_center_3d(self) -> npt.NDArray[np.float64]:
        """(3,) the workspace centre on the table, m."""
        return np.array([self.workspace_center[0], self.workspace_center[1], self.table_z])

    def robot_pose(self) -> npt.NDArray[np.float64]:
        """(4, 4) ``T_world_robot``: at the origin, on the table."""
        return make_transform(t=[0.0, 0.0, self.table_z + self.robot_base_z_offset])


class SceneGenerationError(RuntimeError):
    """No valid scene was found within ``max_attempts``."""


# --------------------------------------------------------------------------- camera


def view_matrix(T_world_cam: npt.NDArray[np.float64]) -> list[float]:
    """pybullet view matrix (16 floats, column-major) of an OpenCV camera pose."""
    T_glcam_world = np.linalg.inv(T_world_cam @ OPENCV_TO_OPENGL)
    return T_glcam_world.flatten(order="F").tolist()


def projection_matrix(
    K: npt.NDArray[np.float64], width: int, height: int, near: float, far: float
) -> list[float]:
    """pybullet projection matrix (16 floats, column-major) of pinhole intrinsics K.

    The tiny renderer traces output pixel (u, v) through NDC
    x = 2(u + RENDER_SAMPLE_U)/W − 1, y = 1 − 2(v + RENDER_SAMPLE_V)/H; the matrix
    puts the OpenCV ray of pixel (u, v) (through u = fx·X/Z + cx) exactly there.
    """
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    P = np.array(
        [
            [2.0 * fx / width, 0.0, 1.0 - 2.0 * (cx + RENDER_SAMPLE_U) / width, 0.0],
            [0.0, 2.0 * fy / height, 2.0 * (cy + RENDER_SAMPLE_V) / height - 1.0, 0.0],
            [0.0, 0.0, -(far + near) / (far - near), -2.0 * far * near / (far - near)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    return P.flatten(order="F").tolist()


def depth_buffer_to_metric(
    buffer: npt.NDArray[np.floating], near: float, far: float
) -> npt.NDArray[np.float32]:
    """(H, W) OpenGL depth buffer in [0, 1] to depth along the camera z axis, m.

    Pixels that hit nothing (d ≈ 1) become NaN.
    """
    d = np.asarray(buffer, dtype=np.float64)
    z = far * near / (far - (far - near) * d)
    return np.where(d >= NO_READING, np.nan, z).astype(np.float32)


def render(
    client: BulletClient,
    K: npt.NDArray[np.float64],
    T_world_cam: npt.NDArray[np.float64],
    camera: CameraConfig,
    shadows: bool = True,
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32], npt.NDArray[np.int32]]:
    """Render with pybullet's CPU (tiny) renderer.

    Returns:
        rgb (H, W, 3) uint8, depth (H, W) float32 m along camera z (NaN: no hit), and
        body (H, W) int32: the pybullet body id seen at each pixel, −1 for none.
    """
    width, height = camera.width, camera.height
    _, _, rgba, buffer, seg = client.getCameraImage(
        width,
        height,
        viewMatrix=view_matrix(T_world_cam),
        projectionMatrix=projection_matrix(K, width, height, camera.near, camera.far),
        renderer=client.ER_TINY_RENDERER,
        shadow=int(shadows),
        lightDirection=list(LIGHT_DIRECTION),
        lightAmbientCoeff=LIGHT_AMBIENT,
        lightDiffuseCoeff=LIGHT_DIFFUSE,
        lightSpecularCoeff=LIGHT_SPECULAR,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()
    depth = depth_buffer_to_metric(np.asarray(buffer).reshape(height, width), camera.near, camera.far)
    seg = np.asarray(seg, dtype=np.int64).reshape(height, width)
    body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1).astype(np.int32)
    return rgb, depth, body


def render_segmented(
    client: BulletClient,
    bodies: list[int],
    K: npt.NDArray[np.float64],
    T_world_cam: npt.NDArray[np.float64],
    camera: CameraConfig,
    shadows: bool = True,
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32], npt.NDArray[np.int32], npt.NDArray[np.int64]]:
    """:func:`render`, with the segmentation of ``bodies`` (object ids 1, 2, ... in that order, 0 elsewhere).

    Returns:
        rgb, depth, segmentation (H, W) int32, and (len(bodies),) each object's visible pixels.
    """
    rgb, depth, body_map = render(client, K, T_world_cam, camera, shadows)
    segmentation = np.zeros(body_map.shape, dtype=np.int32)
    for object_id, body in enumerate(bodies, start=1):
        segmentation[body_map == body] = object_id
    return rgb, depth, segmentation, np.bincount(segmentation.ravel(), minlength=len(bodies) + 1)[1:]


# --------------------------------------------------------------------------- world


def add_table(client: BulletClient, config: SceneGenConfig) -> int:
    """Static wood-textured table top at ``table_z``, centred on the workspace; its body id."""
    half = TABLE_HALF_SIZE
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    uvs = (corners + TABLE_TILE / 2.0) / TABLE_TILE  # workspace centre = a tile centre
    visual = client.createVisualShape(
        client.GEOM_MESH,
        vertices=[[x, y, 0.0] for x, y in corners],
        indices=[0, 1, 2, 0, 2, 3],
        uvs=uvs.tolist(),
        normals=[[0.0, 0.0, 1.0]] * 4,
    )
    collision = client.createCollisionShape(
        client.GEOM_BOX,
        halfExtents=[half, half, TABLE_THICKNESS / 2.0],
        collisionFramePosition=[0.0, 0.0, -TABLE_THICKNESS / 2.0],
    )
    center = config.workspace_center_3d
    table = client.createMultiBody(0.0, collision, visual, basePosition=center.tolist())
    texture = client.loadTexture(f"{pybullet_data_path()}/{TABLE_TEXTURE}")
    client.changeVisualShape(table, -1, textureUniqueId=texture)
    return table


def _new_world(config: SceneGenConfig) -> tuple[BulletClient, int]:
    client = connect_direct()
    client.setGravity(0.0, 0.0, -GRAVITY)
    client.setTimeStep(config.dt)
    return client, add_table(client, config)


def _spawn(
    client: BulletClient, entry: CatalogueEntry, R: npt.NDArray[np.float64], xy: npt.ArrayLike, lowest_z: float
) -> tuple[int, float]:
    """Load ``entry`` rotated by R with its collision points' xy centre at ``xy`` and lowest
    point at ``lowest_z``. Returns the body id and its vertical size, m."""
    body = load_object(client, entry.urdf, entry.scale, make_transform(R))
    points = collision_vertices(client, body)
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    shift = np.array([xy[0] - center[0], xy[1] - center[1], lowest_z - points[:, 2].min()])  # type: ignore[index]
    T = base_link_pose(client, body)
    T[:3, 3] += shift
    client.removeBody(body)
    body = load_object(client, entry.urdf, entry.scale, T)
    add_settling_friction(client, body)
    return body, float(np.ptp(points[:, 2]))


def _footprint_radius(client: BulletClient, entry: CatalogueEntry, R: npt.NDArray[np.float64]) -> float:
    body = load_object(client, entry.urdf, entry.scale, make_transform(R))
    points = collision_vertices(client, body)
    client.removeBody(body)
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return float(np.linalg.norm(points[:, :2] - center[:2], axis=1).max())


def _draw_entries(count: int, config: SceneGenConfig, rng: np.random.Generator) -> list[CatalogueEntry]:
    entries = catalogue()
    named = [e for e in entries if "random_urdfs/" not in e.urdf]
    randoms = [e for e in entries if "random_urdfs/" in e.urdf]
    chosen: list[CatalogueEntry] = []
    while len(chosen) < count:
        pool = named if rng.random() < config.named_object_fraction else randoms
        entry = pool[int(rng.integers(len(pool)))]
        if entry not in chosen:
            chosen.append(entry)
    return chosen


def _object_count(config: SceneGenConfig, rng: np.random.Generator) -> int:
    if config.kind == "single":
        return 1
    low, high = config.packed_count if config.kind == "packed" else config.pile_count
    return int(rng.integers(low, high + 1))


def _place_objects(
    client: BulletClient, config: SceneGenConfig, rng: np.random.Generator
) -> list[tuple[int, CatalogueEntry]] | None:
    """Drop the objects of one attempt; None when a packed layout does not fit."""
    entries = _draw_entries(_object_count(config, rng), config, rng)
    rotations = [random_rotation(rng) for _ in entries]
    center = np.asarray(config.workspace_center, dtype=np.float64)
    if config.kind == "packed":
        radii = [_footprint_radius(client, e, R) for e, R in zip(entries, rotations)]
        positions: list[npt.NDArray[np.float64]] = []
        for radius in radii:
            half = max(config.workspace_size / 2.0 - radius, 0.0)
            for _ in range(config.placement_tries):
                xy = center + rng.uniform(-half, half, size=2)
                if all(
                    np.linalg.norm(xy - p) >= radius + r + config.packed_gap
                    for p, r in zip(positions, radii)
                ):
                    positions.append(xy)
                    break
            else:
                return None
        lowest = [config.table_z + DROP_CLEARANCE] * len(entries)
    else:
        lowest = []
        if config.kind == "single":
            half = config.single_region / 2.0
            positions = [center + rng.uniform(-half, half, size=2)]
        else:
            half = config.pile_region / 2.0
            spread = rng.normal(0.0, config.pile_spread, size=(len(entries), 2))
            positions = list(center + np.clip(spread, -half, half))
    placed = []
    stack_z = config.table_z + DROP_CLEARANCE
    for k, (entry, R, xy) in enumerate(zip(entries, rotations, positions)):
        z = lowest[k] if lowest else stack_z
        body, height = _spawn(client, entry, R, xy, z)
        stack_z = z + height + PILE_LAYER_GAP
        placed.append((body, entry))
    return placed


def on_table_in_workspace(client: BulletClient, body: int, config: SceneGenConfig) -> bool:
    """The body has not sunk through the table and its centre lies inside the workspace."""
    points = collision_vertices(client, body)
    if points[:, 2].min() < config.table_z - SUNK_TOLERANCE:
        return False
    return bool(np.abs(points[:, :2].mean(axis=0) - np.asarray(config.workspace_center)).max() <= config.workspace_size / 2.0)


def _layout_is_valid(client: BulletClient, bodies: list[int], config: SceneGenConfig) -> bool:
    """Objects on the table, inside the workspace, and (packed) not touching each other."""
    if not all(on_table_in_workspace(client, body, config) for body in bodies):
        return False
    if config.kind == "packed":
        for i, a in enumerate(bodies):
            for b in bodies[i + 1 :]:
                if client.getContactPoints(bodyA=a, bodyB=b):
                    return False
    return True


# --------------------------------------------------------------------------- scenes


def generate_scene(
    config: SceneGenConfig | None = None, seed: int = 0, index: int = 0, name: str | None = None
) -> Scene:
    """Generate one scene.

    Args:
        config: what to generate; the defaults (a noisy pile) when None.
        seed: base seed; the scene's random stream is ``default_rng([seed, index])``.
        index: the scene's number in a batch (also part of its default name).
        name: scene name; ``f"{kind}_{index:03d}"`` by default.

    Returns:
        The scene, with segmentation and objects (ids 1..n, URDF base link poses).

    Raises:
        SceneGenerationError: no valid layout within ``config.max_attempts``.
    """
    config = SceneGenConfig() if config is None else config
    name = f"{config.kind}_{index:03d}" if name is None else name
    rng = np.random.default_rng([seed, index])
    K = config.camera.intrinsics()
    T_world_cam = config.camera.pose(config.workspace_center_3d)
    for _ in range(config.max_attempts):
        client, _table = _new_world(config)
        try:
            placed = _place_objects(client, config, rng)
            if placed is None:
                continue
            bodies = [body for body, _ in placed]
            if not settle(client, bodies, config.settle_max_steps):
                continue
            if not _layout_is_valid(client, bodies, config):
                continue
            rgb, depth, segmentation, visible = render_segmented(
                client, bodies, K, T_world_cam, config.camera, config.shadows
            )
            if visible.min() < config.min_visible_pixels:
                continue
            objects = tuple(
                SceneObject(
                    id=object_id,
                    urdf=entry.urdf,
                    scale=entry.scale,
                    T_world_obj=base_link_pose(client, body),
                )
                for object_id, (body, entry) in enumerate(placed, start=1)
            )
        finally:
            client.disconnect()
        if config.noise is not None:
            depth = apply_sensor_noise(depth, K[0, 0], config.noise, rng)
        return Scene(
            name=name,
            rgb=rgb,
            depth=depth,
            K=K,
            T_world_cam=T_world_cam,
            table_z=config.table_z,
            T_world_robot=config.robot_pose(),
            segmentation=segmentation,
            objects=objects,
        )
    raise SceneGenerationError(
        f"scene {name!r}: no valid {config.kind} layout in {config.max_attempts} attempts (seed {seed})"
    )
