"""The Adjust panel (seed 004): the search and view to adjust with, and, on the selected
candidate, the original and the adjusted gripper's box models side by side, the view the
adjustment ran on, the search path and each cost term before and after."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import viser

from app import intents
from app.adjust_view import (
    ADJUST_MODES,
    ADJUST_VIEWS,
    box_edges,
    path_segments,
    term_meanings,
    terms_table,
)
from app.state import ClientState
from app.widgets import Dispatch, on_value, show
from core.planners.adjust import AdjustmentResult

ADJUST_ROOT = "/adjust"
ORIGINAL_COLOR = (150, 150, 150)  # the seed's Fig. 1 draws the gripper model in grey
ADJUSTED_COLOR = (40, 180, 80)
CLOUD_COLOR = (255, 140, 0)
PATH_COLOR = (220, 30, 30)
CLOUD_POINT_SIZE = 0.003  # m, the adjustment's voxel


@dataclass
class AdjustGui:
    """Handles of the Adjust panel."""

    gui_mode: viser.GuiDropdownHandle
    gui_view: viser.GuiDropdownHandle
    gui_status: viser.GuiMarkdownHandle
    gui_table: viser.GuiMarkdownHandle


class AdjustPanel:
    """One client's Adjust controls and drawings."""

    def __init__(self, client: viser.ClientHandle, dispatch: Dispatch) -> None:
        self.client = client
        gui = client.gui
        with gui.add_folder("Adjust (seed 004)", expand_by_default=False):
            gui_mode = gui.add_dropdown("Adjust", ADJUST_MODES, initial_value=ADJUST_MODES[0],
                                        hint="Adjust the 10 best candidates: local (the pose and two 45° turns) or global (a grid)")
            gui_view = gui.add_dropdown("Adjust on", ADJUST_VIEWS, initial_value=ADJUST_VIEWS[0],
                                        hint="The scene's cloud, or the near-field view of a camera on the hand (simulated)")
            gui_status = gui.add_markdown("")
            gui_table = gui.add_markdown("")
            with gui.add_folder("Cost terms", expand_by_default=False):
                gui.add_markdown(term_meanings())
        self.gui = AdjustGui(gui_mode, gui_view, gui_status, gui_table)
        on_value(gui_mode, dispatch, lambda v: intents.SetAdjust(v))
        on_value(gui_view, dispatch, lambda v: intents.SetAdjustView(v))
        self._nodes: list[viser.SceneNodeHandle] = []

    def render(self, state: ClientState) -> None:
        show(self.gui.gui_mode, state.adjust)
        show(self.gui.gui_view, state.adjust_view)

    def status(self, text: str) -> None:
        """One line under the controls (progress, or how many candidates were adjusted)."""
        self.gui.gui_status.content = text

    def show(self, result: AdjustmentResult, cloud: npt.NDArray[np.float32] | None, search: str, view: str) -> None:
        """Draw one candidate's adjustment (replaces the last one)."""
        scene = self.client.scene
        with self.client.atomic():
            self._remove()
            original = box_edges(result.T_initial)
            adjusted = box_edges(result.T_adjusted, opening=result.width)
            self._nodes = [
                scene.add_line_segments(f"{ADJUST_ROOT}/original", points=original, colors=ORIGINAL_COLOR,
                                        thickness=2.0, thickness_units="screen"),
                scene.add_line_segments(f"{ADJUST_ROOT}/adjusted", points=adjusted, colors=ADJUSTED_COLOR,
                                        thickness=3.0, thickness_units="screen"),
                scene.add_line_segments(f"{ADJUST_ROOT}/path", points=path_segments(result), colors=PATH_COLOR,
                                        thickness=4.0, thickness_units="screen"),
                scene.add_point_cloud(f"{ADJUST_ROOT}/path_poses", points=result.path[:, :3, 3].astype(np.float32),
                                      colors=PATH_COLOR, point_size=0.004, point_shape="circle"),
            ]
            if cloud is not None and len(cloud):
                self._nodes.append(scene.add_point_cloud(
                    f"{ADJUST_ROOT}/cloud", points=cloud, colors=CLOUD_COLOR, point_size=CLOUD_POINT_SIZE,
                    point_shape="square", precision="float32",
                ))
        self.gui.gui_table.content = terms_table(result, search, view)

    def clear(self, note: str = "") -> None:
        """Remove the drawings and the table."""
        with self.client.atomic():
            self._remove()
        self.gui.gui_table.content = note

    def _remove(self) -> None:
        for node in self._nodes:
            node.remove()
        self._nodes = []
