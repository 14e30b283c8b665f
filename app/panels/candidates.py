"""The candidates in 3D: one batched glyph node for all (colours and visibility updated in
place), and the selected candidate drawn full size. A click on a glyph becomes a
``SelectIndex`` intent."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import viser

from app import intents
from app.candidates_view import add_candidates, clear_selected, draw_selected, instance_scales
from app.widgets import Dispatch
from core.grasps import GraspSet, GripperSpec


class CandidatesLayer:
    """One client's candidate nodes."""

    def __init__(self, client: viser.ClientHandle, dispatch: Dispatch) -> None:
        self.client = client
        self.dispatch = dispatch
        self.glyphs: viser.BatchedMeshHandle | None = None
        self.selected_nodes: list[viser.SceneNodeHandle] = []

    def show(self, grasps: GraspSet, colors: npt.NDArray[np.uint8], mask: npt.NDArray[np.bool_]) -> None:
        """Replace the glyph node by one for ``grasps`` (one message), and drop the selection."""
        with self.client.atomic():
            if self.glyphs is not None:
                self.glyphs.remove()
            self.glyphs = add_candidates(self.client.scene, grasps, colors, mask)
            clear_selected(self.selected_nodes)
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
            self.glyphs.batched_colors = np.ascontiguousarray(colors, dtype=np.uint8)

    def set_mask(self, grasps: GraspSet, mask: npt.NDArray[np.bool_]) -> None:
        """New visibility only: hidden instances get scale 0."""
        if self.glyphs is not None:
            self.glyphs.batched_scales = instance_scales(grasps, mask)

    def show_selected(
        self, grasps: GraspSet, index: int, gripper: GripperSpec,
        spheres: list[tuple[npt.NDArray[np.float64], float]] | None,
    ) -> None:
        with self.client.atomic():
            clear_selected(self.selected_nodes)
            self.selected_nodes.extend(draw_selected(self.client.scene, grasps, index, gripper, spheres))

    def clear_selected(self) -> None:
        clear_selected(self.selected_nodes)

    def close(self) -> None:
        self.selected_nodes.clear()
        self.glyphs = None
