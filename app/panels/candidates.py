"""The candidates in 3D: one batched glyph node for all (colours and visibility updated in
place), and the selected candidate drawn as the executing hand. A click on a glyph becomes
a ``SelectIndex`` intent."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import viser

from app import intents
from app.candidates_view import SelectedView, add_candidates, instance_scales, linear_colors
from app.widgets import Dispatch
from core.grasps import GraspSet


class CandidatesLayer:
    """One client's candidate nodes."""

    def __init__(self, client: viser.ClientHandle, dispatch: Dispatch) -> None:
        self.client = client
        self.dispatch = dispatch
        self.glyphs: viser.BatchedMeshHandle | None = None
        self.selected = SelectedView(client.scene)
        self._scales: npt.NDArray[np.float32] | None = None

    def show(self, grasps: GraspSet, colors: npt.NDArray[np.uint8], drawn: npt.NDArray[np.bool_]) -> None:
        """Replace the glyph node by one for ``grasps`` (one message), and hide the selection."""
        with self.client.atomic():
            if self.glyphs is not None:
                self.glyphs.remove()
            self.glyphs = add_candidates(self.client.scene, grasps, colors, drawn)
            self._scales = None
            self.selected.hide()
        self._bind_click(self.glyphs)

    def _bind_click(self, glyphs: viser.BatchedMeshHandle) -> None:
        dispatch = self.dispatch

        @glyphs.on_click
        async def _(event: viser.SceneNodePointerEvent) -> None:
            if event.instance_index is not None:
                dispatch(intents.SelectIndex(event.instance_index))

    def set_colors(self, colors: npt.NDArray[np.uint8]) -> None:
        """New colours only (no geometry)."""
        if self.glyphs is not None:
            self.glyphs.batched_colors = linear_colors(colors)

    def set_drawn(self, grasps: GraspSet, drawn: npt.NDArray[np.bool_]) -> None:
        """New visibility only: glyphs not drawn get scale 0 (nothing is sent when it is unchanged)."""
        if self.glyphs is None:
            return
        scales = instance_scales(grasps, drawn)
        if self._scales is not None and np.array_equal(scales, self._scales):
            return
        self._scales = scales
        self.glyphs.batched_scales = scales

    def show_selected(
        self, grasps: GraspSet, index: int, spheres: list[tuple[npt.NDArray[np.float64], float]] | None,
        visible: bool = True,
    ) -> None:
        """Draw candidate ``index`` as the hand opened to its width (moves the existing nodes)."""
        with self.client.atomic():
            self.selected.show(
                grasps.T_world_grasp[index], float(grasps.width[index]), grasps.contacts_world[index], spheres, visible
            )

    def clear_selected(self) -> None:
        self.selected.hide()

    def set_selected_visible(self, visible: bool) -> None:
        """Hide the selection during a replay, show it again after."""
        self.selected.set_visible(visible)

    def close(self) -> None:
        self.selected.close()
        self.glyphs = None
