"""Candidates in 3D: one batched glyph node for all, and the selected one drawn full size.

A glyph is a small gripper in the grasp frame (FORMATS.md: +z approach, +y closing):
two fingers and the contact line (no palm: a few hundred palms would hide the object). Its
y axis is scaled per instance by the candidate's width, so one mesh serves every opening.
Colours are sent linearised (``linear_colors``): three.js treats instance colours as linear
and brightens them on output, which washed them out beside the legend.

The selected candidate is the executing hand itself (the Franka Panda hand's visual
meshes, opened to the candidate's width), translucent, with its contacts and approach
line drawn through it. Its nodes are made once per client and then only moved, so a
new selection sends a few poses, not meshes, and no node is touched after its removal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh
import viser

from app.convert import pose_of, poses_of
from core.grasps import GraspSet, GripperSpec

CANDIDATES_NODE = "/candidates/glyphs"
SELECTED_ROOT = "/candidates/selected"
HIGHLIGHT = (255, 40, 200)
CONTACT_COLOR = (255, 255, 255)
APPROACH_COLOR = (255, 140, 0)
SPHERE_COLOR = (80, 160, 255)
SPHERE_OPACITY = 0.3
SELECTED_OPACITY = 0.45  # see the object and the contacts through the full-size fingers
PALM_OPACITY = 0.2  # the hand body is large beside the object: fainter still
HAND_COLOR = (235, 80, 200)
APPROACH_LENGTH = 0.10  # m drawn back along -z (the pregrasp side) from the grasp centre
GLYPH_MATERIAL = "toon3"  # flat bands: the glyphs' colours stay those of the legend
N_SPHERES = 3  # seed 001 §3.4.4

@dataclass(frozen=True)
class GlyphStyle:
    """Glyph dimensions in metres (the small, schematic gripper of every candidate)."""

    # Slim on purpose: a few hundred of them must not hide the object they grasp (issue 13 §3).
    finger_length: float = 0.018
    finger_side: float = 0.0018  # x extent of the fingers
    finger_frac: float = 0.04  # finger thickness along y, as a fraction of the width
    bar_side: float = 0.0006  # the contact line's cross-section


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo), np.asarray(hi)
    box = trimesh.creation.box(extents=hi_a - lo_a)
    box.apply_translation((lo_a + hi_a) / 2.0)
    return box


def glyph_mesh(
    style: GlyphStyle = GlyphStyle(),
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int32]]:
    """The unit-width glyph: vertices (V, 3) and faces (F, 3); y ∈ [-0.5, 0.5] spans the width."""
    half_x, t, d = style.finger_side / 2, style.finger_frac, style.finger_length
    b = style.bar_side / 2
    parts = [
        _box((-half_x, -0.5 - t, -d), (half_x, -0.5, 0.0)),  # finger 1
        _box((-half_x, 0.5, -d), (half_x, 0.5 + t, 0.0)),  # finger 2
        _box((-b, -0.5, -b), (b, 0.5, b)),  # contact line
    ]
    mesh = trimesh.util.concatenate(parts)
    return mesh.vertices.astype(np.float32), mesh.faces.astype(np.int32)


def gripper_mesh(gripper: GripperSpec, width: float) -> trimesh.Trimesh:
    """The full-size gripper opened to ``width``, in the grasp frame (contacts at y = ±width/2)."""
    fw, ft, d = gripper.finger_width, gripper.finger_thickness, gripper.finger_depth
    palm_x, palm_y, palm_z = gripper.palm_size
    half = width / 2.0
    parts = [
        _box((-fw / 2, -half - ft, -d), (fw / 2, -half, 0.0)),
        _box((-fw / 2, half, -d), (fw / 2, half + ft, 0.0)),
        _box((-palm_x / 2, -palm_y / 2, -d - palm_z), (palm_x / 2, palm_y / 2, -d)),
    ]
    return trimesh.util.concatenate(parts)


def linear_colors(colors: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """(N, 3) sRGB colours as the linear values three.js expects of instance colours, so the
    drawn glyph shows the legend's sRGB colour (the sRGB transfer function, IEC 61966-2-1)."""
    c = np.asarray(colors, dtype=np.float64) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return np.rint(255.0 * linear).astype(np.uint8)


def instance_scales(grasps: GraspSet, visible: npt.NDArray[np.bool_]) -> npt.NDArray[np.float32]:
    """(N, 3) per-instance scales: y = width, hidden instances collapse to 0."""
    scales = np.ones((len(grasps), 3), dtype=np.float32)
    scales[:, 1] = np.maximum(grasps.width, 1e-3)
    scales[~visible] = 0.0
    return scales


def add_candidates(
    scene_api: viser.SceneApi,
    grasps: GraspSet,
    colors: npt.NDArray[np.uint8],
    visible: npt.NDArray[np.bool_],
    style: GlyphStyle = GlyphStyle(),
) -> viser.BatchedMeshHandle:
    """Add (or replace) the one batched node of all candidate glyphs."""
    vertices, faces = glyph_mesh(style)
    wxyzs, positions = poses_of(grasps.T_world_grasp)
    return scene_api.add_batched_meshes_simple(
        CANDIDATES_NODE,
        vertices=vertices,
        faces=faces,
        batched_wxyzs=wxyzs,
        batched_positions=positions,
        batched_scales=instance_scales(grasps, visible),
        batched_colors=linear_colors(colors),
        cast_shadow=False,
        receive_shadow=False,
        lod="off",
        material=GLYPH_MATERIAL,
    )


@dataclass(frozen=True)
class HandParts:
    """The Panda hand's visual meshes in the grasp frame (TCP at the origin), fingers closed.

    Each finger moves along ±y by half the opening (``panda_finger_joint1`` and its mimic).
    """

    palm: trimesh.Trimesh
    left: trimesh.Trimesh  # +y finger
    right: trimesh.Trimesh  # -y finger


_HAND_PARTS: HandParts | None = None


def panda_hand_parts() -> HandParts:
    """Load (once per process) the Panda hand's meshes from pybullet_data."""
    global _HAND_PARTS
    if _HAND_PARTS is None:
        import yourdfpy

        from sim.robot import TCP_OFFSET, hand_urdf_path

        urdf = yourdfpy.URDF.load(str(hand_urdf_path()), load_meshes=True)
        urdf.update_cfg([0.0])
        shift = trimesh.transformations.translation_matrix([0.0, 0.0, -TCP_OFFSET])  # hand frame -> grasp frame
        parts = {}
        for link in ("panda_hand", "panda_leftfinger", "panda_rightfinger"):
            meshes = []
            for name in urdf.scene.graph.nodes_geometry:
                transform, geometry = urdf.scene.graph[name]
                if urdf.scene.graph.transforms.parents.get(name) == link or name.startswith(link):
                    mesh = urdf.scene.geometry[geometry].copy()
                    mesh.apply_transform(shift @ transform)
                    meshes.append(mesh)
            parts[link] = trimesh.util.concatenate(meshes) if meshes else trimesh.Trimesh()
        # The hand body is near convex: its hull (~1.5k faces instead of ~20k vertices) keeps the
        # selection light to draw in software WebGL.
        palm = parts["panda_hand"].convex_hull if len(parts["panda_hand"].faces) else parts["panda_hand"]
        _HAND_PARTS = HandParts(palm, parts["panda_leftfinger"], parts["panda_rightfinger"])
    return _HAND_PARTS


def approach_segment(T_world_grasp: npt.NDArray[np.float64], length: float = APPROACH_LENGTH) -> npt.NDArray[np.float32]:
    """(1, 2, 3) the approach line: from ``length`` back along the grasp's -z to its centre."""
    centre = T_world_grasp[:3, 3]
    start = centre - length * T_world_grasp[:3, 2]
    return np.stack([start, centre])[None].astype(np.float32)


class SelectedView:
    """The selected candidate's nodes in one client's scene: made once, then moved."""

    def __init__(self, scene_api: viser.SceneApi) -> None:
        self.scene_api = scene_api
        self._root: viser.FrameHandle | None = None
        self._left: viser.MeshHandle | None = None
        self._right: viser.MeshHandle | None = None
        self._contacts: viser.PointCloudHandle | None = None
        self._contact_line: viser.LineSegmentsHandle | None = None
        self._approach: viser.LineSegmentsHandle | None = None
        self._spheres: list[viser.IcosphereHandle] = []
        self._sphere_radius: float | None = None
        self._nodes: list[viser.SceneNodeHandle] = []
        self.visible = False

    def _build(self, contacts: npt.NDArray[np.float32], approach: npt.NDArray[np.float32]) -> None:
        api = self.scene_api
        parts = panda_hand_parts()
        self._root = api.add_frame(f"{SELECTED_ROOT}/hand", show_axes=False)
        common = {"color": HAND_COLOR, "opacity": SELECTED_OPACITY, "cast_shadow": False, "receive_shadow": False}
        palm = api.add_mesh_simple(
            f"{SELECTED_ROOT}/hand/palm", vertices=parts.palm.vertices.astype(np.float32),
            faces=parts.palm.faces.astype(np.int32), **{**common, "opacity": PALM_OPACITY},
        )
        self._left = api.add_mesh_simple(
            f"{SELECTED_ROOT}/hand/left", vertices=parts.left.vertices.astype(np.float32),
            faces=parts.left.faces.astype(np.int32), **common,
        )
        self._right = api.add_mesh_simple(
            f"{SELECTED_ROOT}/hand/right", vertices=parts.right.vertices.astype(np.float32),
            faces=parts.right.faces.astype(np.int32), **common,
        )
        self._contacts = api.add_point_cloud(
            f"{SELECTED_ROOT}/contacts", points=contacts, colors=CONTACT_COLOR, point_size=0.006,
            point_shape="circle", precision="float32",
        )
        self._contact_line = api.add_line_segments(
            f"{SELECTED_ROOT}/contact_line", points=contacts[None, :2], colors=HIGHLIGHT, thickness=3.0, thickness_units="screen",
        )
        self._approach = api.add_line_segments(
            f"{SELECTED_ROOT}/approach", points=approach, colors=APPROACH_COLOR, thickness=3.0, thickness_units="screen",
        )
        self._nodes = [self._root, palm, self._left, self._right, self._contacts, self._contact_line, self._approach]

    def _set_spheres(self, spheres: list[tuple[npt.NDArray[np.float64], float]]) -> None:
        radius = spheres[0][1] if spheres else None
        if radius != self._sphere_radius:
            for handle in self._spheres:
                handle.remove()
            self._spheres = [
                self.scene_api.add_icosphere(
                    f"{SELECTED_ROOT}/sphere_{i}", radius=float(radius), color=SPHERE_COLOR, opacity=SPHERE_OPACITY,
                    cast_shadow=False, receive_shadow=False,
                )
                for i in range(len(spheres))
            ] if radius is not None else []
            self._sphere_radius = radius
        for handle, (centre, _) in zip(self._spheres, spheres):
            handle.position = tuple(float(c) for c in centre)
            handle.visible = self.visible

    def show(
        self, T_world_grasp: npt.NDArray[np.float64], width: float, contacts_world: npt.NDArray[np.float64],
        spheres: list[tuple[npt.NDArray[np.float64], float]] | None, visible: bool = True,
    ) -> None:
        """Pose the hand at a grasp, opened to ``width`` m, with its contacts and feature spheres."""
        contacts = np.ascontiguousarray(contacts_world, dtype=np.float32)
        approach = approach_segment(T_world_grasp)
        if self._root is None:
            self._build(contacts, approach)
        else:
            self._contacts.points = contacts  # type: ignore[union-attr]
            self._contact_line.points = contacts[None, :2]  # type: ignore[union-attr]
            self._approach.points = approach  # type: ignore[union-attr]
        wxyz, position = pose_of(T_world_grasp)
        self._root.wxyz, self._root.position = wxyz, position  # type: ignore[union-attr]
        half = float(width) / 2.0
        self._left.position = (0.0, half, 0.0)  # type: ignore[union-attr]
        self._right.position = (0.0, -half, 0.0)  # type: ignore[union-attr]
        self.set_visible(visible)
        self._set_spheres(spheres or [])

    def set_visible(self, visible: bool) -> None:
        """Show or hide every node of the selection (e.g. during a replay)."""
        if visible == self.visible and self._root is not None and self._root.visible == visible:
            return
        self.visible = visible
        for handle in (*self._nodes, *self._spheres):
            handle.visible = visible

    def hide(self) -> None:
        self.set_visible(False)

    def close(self) -> None:
        self._nodes.clear()
        self._spheres.clear()
        self._root = None
