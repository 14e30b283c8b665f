"""Seed 003's annulus objects: a generated ring (a roll of tape) and dedicated scenes of rings.

Seed 003 picks power-supply tape rolls, lying flat or standing, alone or in a random bin.
Nothing in ``pybullet_data``'s 0–499 catalogue is a ring, so the project makes one:
:func:`write_annulus` writes a ring of :class:`AnnulusSpec` as one OBJ of ``sectors``
convex prisms (pybullet makes one convex hull per ``o`` group, so the hole stays open to
the physics) and a URDF that uses it for both collision and visual. The files go into the
scene folder and the scene's ``urdf`` is ``annulus.urdf``, a path relative to that folder
(FORMATS.md): such a scene is built with ``build_world(scene, scene_dir=folder)``.

:func:`generate_annulus_scene` is a dedicated generator, beside ``sim.scenegen`` and
separate from it (the shipped scenes and the trained model depend on what
``generate_scene`` draws for a seed; this never changes that): ``count`` rings, each lying
flat with a random yaw, standing on its rim, or dropped in a random orientation into a
pile, settled on the same table under the same camera and sensor noise as
``sim.scenegen``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core.scene import Scene, SceneObject
from core.transforms import make_transform
from sim.bullet import connect_direct
from sim.objects import (
    add_settling_friction,
    base_link_pose,
    collision_vertices,
    load_object,
    random_rotation,
    settle,
)
from sim.scenegen import GRAVITY, SceneGenConfig, add_table, on_table_in_workspace, render_segmented

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

ANNULUS_URDF = "annulus.urdf"
ANNULUS_OBJ = "annulus.obj"
POSES = ("lying", "standing", "pile")
DROP_CLEARANCE = 0.002  # m: a lying or standing ring starts this far above the table
PILE_DROP_CLEARANCE = 0.005  # m: the first ring of a pile (sim.scenegen's DROP_CLEARANCE)
PILE_LAYER_GAP = 0.01  # m between stacked drop positions (sim.scenegen's PILE_LAYER_GAP)
LYING_MAX_TILT_DEG = 10.0  # a "lying" ring's axis may settle this far from vertical
STANDING_MIN_TILT_DEG = 80.0  # a "standing" ring's axis must stay this close to horizontal
MAX_RINGS = 12


@dataclass(frozen=True)
class AnnulusSpec:
    """A ring: a tape roll scaled to the Panda hand (metres, kilograms).

    Attributes:
        outer_radius: m (5 cm across: the 8 cm Panda opening takes it with the
            centre-point planner's 1 cm clearance).
        inner_radius: m (the hole: 2.8 cm across).
        height: m (the roll's width).
        sectors: convex prisms around the ring (16: the faceted rim is 0.5 mm off the circle).
        mass: kg.
    """

    outer_radius: float = 0.025
    inner_radius: float = 0.014
    height: float = 0.02
    sectors: int = 16
    mass: float = 0.05

    def __post_init__(self) -> None:
        if not 0 < self.inner_radius < self.outer_radius:
            raise ValueError(
                f"AnnulusSpec.inner_radius: expected 0 < inner < outer radius, got {self.inner_radius}, {self.outer_radius}"
            )
        if not self.height > 0 or not self.mass > 0:
            raise ValueError(f"AnnulusSpec.height/mass: expected > 0, got {self.height}, {self.mass}")
        if self.sectors < 6:
            raise ValueError(f"AnnulusSpec.sectors: expected at least 6, got {self.sectors}")


def annulus_sectors(spec: AnnulusSpec) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The ring as ``sectors`` convex prisms about the z axis, its mid-height at z = 0.

    Returns:
        vertices (sectors, 8, 3) m: inner and outer corners at each end of the sector's arc,
        bottom then top; faces (12, 3) vertex indices into one sector's 8, counter-clockwise
        seen from outside.
    """
    angles = np.linspace(0.0, 2.0 * np.pi, spec.sectors + 1)
    half = spec.height / 2.0
    sectors = []
    for a0, a1 in itertools.pairwise(angles):
        ring = []
        for z in (-half, half):
            for radius in (spec.inner_radius, spec.outer_radius):
                for a in (a0, a1):
                    ring.append([radius * math.cos(a), radius * math.sin(a), z])
        sectors.append(ring)
    # Corner index = 4·top + 2·outer + end (end 0 at a0, 1 at a1).
    faces = np.array([
        [0, 1, 3], [0, 3, 2],  # bottom (z = −h/2), seen from below
        [4, 6, 7], [4, 7, 5],  # top
        [2, 3, 7], [2, 7, 6],  # outer wall
        [0, 4, 5], [0, 5, 1],  # inner wall
        [0, 2, 6], [0, 6, 4],  # the a0 end
        [1, 5, 7], [1, 7, 3],  # the a1 end
    ], dtype=np.int64)
    return np.asarray(sectors, dtype=np.float64), faces


def annulus_obj_text(spec: AnnulusSpec) -> str:
    """Wavefront OBJ of the ring: one ``o`` group (a convex hull for pybullet) per sector."""
    vertices, faces = annulus_sectors(spec)
    lines = ["# GraspLab annulus (seed 003's tape roll), generated by sim.annulus"]
    for k, corners in enumerate(vertices):
        lines.append(f"o sector_{k:02d}")
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in corners]
        base = 8 * k + 1  # OBJ indices count from 1 over the whole file
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def annulus_urdf_text(spec: AnnulusSpec) -> str:
    """URDF of one rigid ring whose collision and visual are :data:`ANNULUS_OBJ`."""
    r2 = spec.inner_radius**2 + spec.outer_radius**2
    ixx = spec.mass * (3.0 * r2 + spec.height**2) / 12.0  # a thick-walled tube about a diameter
    izz = spec.mass * r2 / 2.0  # about its axis
    mesh = f'<geometry><mesh filename="{ANNULUS_OBJ}" scale="1 1 1"/></geometry>'
    return (
        '<?xml version="1.0"?>\n'
        '<robot name="annulus">\n'
        '  <link name="ring">\n'
        f'    <inertial><origin xyz="0 0 0"/><mass value="{spec.mass}"/>'
        f'<inertia ixx="{ixx:.3e}" ixy="0" ixz="0" iyy="{ixx:.3e}" iyz="0" izz="{izz:.3e}"/></inertial>\n'
        f'    <visual>{mesh}<material name="tape"><color rgba="0.85 0.75 0.2 1"/></material></visual>\n'
        f"    <collision>{mesh}</collision>\n"
        "  </link>\n"
        "</robot>\n"
    )


def write_annulus(folder: str | Path, spec: AnnulusSpec | None = None) -> str:
    """Write :data:`ANNULUS_URDF` and :data:`ANNULUS_OBJ` into ``folder``; the urdf reference (relative to it)."""
    spec = AnnulusSpec() if spec is None else spec
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ANNULUS_OBJ).write_text(annulus_obj_text(spec))
    (folder / ANNULUS_URDF).write_text(annulus_urdf_text(spec))
    return ANNULUS_URDF


@dataclass(frozen=True)
class AnnulusSceneConfig:
    """A scene of rings.

    Attributes:
        pose: ``lying`` (flat, random yaw), ``standing`` (on its rim, axis horizontal,
            random yaw) or ``pile`` (random orientations dropped into the pile region).
        count: rings (seed 003: one unstacked, or a random bin).
        spec: the ring.
        scene: table, camera, sensor noise, regions and settling of ``sim.scenegen``.
    """

    pose: str = "lying"
    count: int = 1
    spec: AnnulusSpec = field(default_factory=AnnulusSpec)
    scene: SceneGenConfig = field(default_factory=SceneGenConfig)

    def __post_init__(self) -> None:
        if self.pose not in POSES:
            raise ValueError(f"AnnulusSceneConfig.pose: expected one of {POSES}, got {self.pose!r}")
        if not 1 <= self.count <= MAX_RINGS:
            raise ValueError(f"AnnulusSceneConfig.count: expected 1..{MAX_RINGS}, got {self.count}")


def _ring_rotation(pose: str, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """(3, 3) a ring's rotation: a random yaw (lying), on its rim then yawed (standing), uniform (pile)."""
    yaw = float(rng.uniform(0.0, 2.0 * np.pi))
    Rz = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    if pose == "lying":
        return Rz
    if pose == "standing":
        return Rz @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # axis along world y, then yawed
    return random_rotation(rng)


def generate_annulus_scene(
    folder: str | Path, config: AnnulusSceneConfig | None = None, seed: int = 0, index: int = 0
) -> Scene:
    """Rings settled on the table, rendered; the ring's files are written into ``folder``.

    Args:
        folder: the scene folder (the objects' ``urdf`` is relative to it).
        config: what to generate (one lying ring by default).
        seed: base seed; the scene's stream is ``default_rng([seed, index])``.
        index: the scene's number (its name is ``annulus_<pose>_<index:03d>``).

    Returns:
        The scene, with segmentation and objects (ids 1..count).

    Raises:
        RuntimeError: no valid layout (each ring on the table, in the workspace, visible)
            within ``config.scene.max_attempts``.
    """
    config = AnnulusSceneConfig() if config is None else config
    gen = config.scene
    urdf = write_annulus(folder, config.spec)
    rng = np.random.default_rng([seed, index])
    name = f"annulus_{config.pose}_{index:03d}"
    K, T_world_cam = gen.camera.intrinsics(), gen.camera.pose(gen.workspace_center_3d)
    centre = np.asarray(gen.workspace_center, dtype=np.float64)
    for _ in range(gen.max_attempts):
        client = connect_direct()
        try:
            client.setGravity(0.0, 0.0, -GRAVITY)
            client.setTimeStep(gen.dt)
            add_table(client, gen)
            bodies, stack_z = [], gen.table_z + PILE_DROP_CLEARANCE
            for _k in range(config.count):
                R = _ring_rotation(config.pose, rng)
                if config.pose == "pile":
                    xy = centre + np.clip(rng.normal(0.0, gen.pile_spread, 2), -gen.pile_region / 2, gen.pile_region / 2)
                else:
                    half = (gen.single_region if config.count == 1 else gen.workspace_size) / 2.0
                    xy = centre + rng.uniform(-half, half, size=2)
                body = load_object(client, urdf, 1.0, make_transform(R), folder)
                points = collision_vertices(client, body)
                client.removeBody(body)
                lowest = stack_z if config.pose == "pile" else gen.table_z + DROP_CLEARANCE
                shift = [xy[0] - points[:, 0].mean(), xy[1] - points[:, 1].mean(), lowest - points[:, 2].min()]
                body = load_object(client, urdf, 1.0, make_transform(R, shift), folder)
                add_settling_friction(client, body)
                bodies.append(body)
                if config.pose == "pile":
                    stack_z += float(np.ptp(points[:, 2])) + PILE_LAYER_GAP
            if not settle(client, bodies, gen.settle_max_steps):
                continue
            if not _rings_valid(client, bodies, config):
                continue
            rgb, depth, segmentation, visible = render_segmented(client, bodies, K, T_world_cam, gen.camera, gen.shadows)
            if visible.min() < gen.min_visible_pixels:
                continue
            objects = tuple(SceneObject(k, urdf, 1.0, base_link_pose(client, b)) for k, b in enumerate(bodies, start=1))
        finally:
            client.disconnect()
        if gen.noise is not None:
            from core.sensor_noise import apply_sensor_noise

            depth = apply_sensor_noise(depth, K[0, 0], gen.noise, rng)
        return Scene(name=name, rgb=rgb, depth=depth, K=K, T_world_cam=T_world_cam, table_z=gen.table_z,
                     T_world_robot=gen.robot_pose(), segmentation=segmentation, objects=objects)
    raise RuntimeError(f"scene {name!r}: no valid {config.pose} layout of {config.count} rings in {gen.max_attempts} attempts")


def ring_axis(T_world_obj: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(3,) the ring's axis in the world (its local z)."""
    return np.asarray(T_world_obj, dtype=np.float64)[:3, 2]


def _rings_valid(client: BulletClient, bodies: list[int], config: AnnulusSceneConfig) -> bool:
    """On the table, inside the workspace, and still lying or standing when asked to."""
    for body in bodies:
        if not on_table_in_workspace(client, body, config.scene):
            return False
        tilt = math.degrees(math.acos(min(1.0, abs(float(ring_axis(base_link_pose(client, body))[2])))))
        if (config.pose == "lying" and tilt > LYING_MAX_TILT_DEG) or (config.pose == "standing" and tilt < STANDING_MIN_TILT_DEG):
            return False
    return True
