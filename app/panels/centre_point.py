"""The centre-point overlay (seed 003 §3.3): on a selected centre-point candidate, the centre,
the three region points, the plane through them and its normal; a marked candidate's reason."""

from __future__ import annotations

import numpy as np
import viser

from app.centre_point_view import CentrePointParts
from app.markup import md_text

CENTRE_ROOT = "/centre_point"
CENTRE_COLOR = (255, 215, 0)
REGION_COLOR = (30, 120, 255)
PLANE_COLOR = (30, 120, 255)
PLANE_OPACITY = 0.35
NORMAL_COLOR = (20, 20, 20)


class CentrePointOverlay:
    """One client's centre-point drawings and the status line under them."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        with client.gui.add_folder("Centre point (seed 003)", expand_by_default=False):
            self.gui_status = client.gui.add_markdown("Select a centre-point candidate.")
        self._nodes: list[viser.SceneNodeHandle] = []

    def show(self, parts: CentrePointParts | None) -> None:
        """Draw ``parts`` (replacing the last ones); None removes the drawings."""
        scene = self.client.scene
        with self.client.atomic():
            self._remove()
            if parts is None:
                self.gui_status.content = "Select a centre-point candidate."
                return
            finite = parts.region_points[np.all(np.isfinite(parts.region_points), axis=1)]
            self._nodes = [
                scene.add_point_cloud(f"{CENTRE_ROOT}/centre", points=parts.centre[None].astype(np.float32),
                                      colors=CENTRE_COLOR, point_size=0.008, point_shape="circle"),
                scene.add_line_segments(f"{CENTRE_ROOT}/normal", points=parts.normal_segment.astype(np.float32),
                                        colors=NORMAL_COLOR, thickness=4.0, thickness_units="screen"),
                scene.add_mesh_simple(f"{CENTRE_ROOT}/plane", vertices=parts.plane.astype(np.float32),
                                      faces=np.array([[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]], dtype=np.int32),
                                      color=PLANE_COLOR, opacity=PLANE_OPACITY, cast_shadow=False, receive_shadow=False),
            ]
            if len(finite):
                self._nodes.append(scene.add_point_cloud(
                    f"{CENTRE_ROOT}/abc", points=finite.astype(np.float32), colors=REGION_COLOR, point_size=0.007,
                    point_shape="circle",
                ))
        tilt = float(np.degrees(np.arccos(np.clip(parts.normal[2], -1.0, 1.0))))
        self.gui_status.content = (f"**{md_text(parts.status)}**: {md_text(parts.meaning)} · plane tilt {tilt:.1f}° · "
                                   "yellow: centre, blue: A B C and their plane, black: the normal")

    def clear(self) -> None:
        with self.client.atomic():
            self._remove()

    def _remove(self) -> None:
        for node in self._nodes:
            node.remove()
        self._nodes = []
