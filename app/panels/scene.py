"""The Scene panel: the scene dropdown, depth-filter switches, status line and images (with the
CNN planner's rectangles, ``app.rect_overlay``); and the scene's cloud, table and frustum in 3D."""

from __future__ import annotations

import dataclasses
import logging
import os
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import viser

from app import intents
from app.markup import md_text
from app.rect_overlay import CNN_PLANNER, TOP_OPTIONS, labeled_rectangles, rectangle_images
from app.scene_view import ViewStyle, depth_false_colour, draw_scene, framing_view, view_camera
from app.state import FILL_MODES, ClientState
from app.widgets import Dispatch, on_press, on_value, show, show_options
from core.errors import GraspLabError
from core.scene import Scene

logger = logging.getLogger("grasplab.app")
GUI_IMAGE_WIDTH = 320  # px, images in the side panel are downsized to this width


def downsize(image: np.ndarray, width: int = GUI_IMAGE_WIDTH) -> np.ndarray:
    """Resize an image to ``width`` pixels wide, keeping its aspect ratio."""
    import cv2

    height = max(1, round(image.shape[0] * width / image.shape[1]))
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)


@dataclass
class SceneGui:
    """Handles of the scene panel."""

    gui_scene: viser.GuiDropdownHandle
    gui_status: viser.GuiMarkdownHandle
    gui_filtered: viser.GuiCheckboxHandle
    gui_median: viser.GuiCheckboxHandle
    gui_fill: viser.GuiDropdownHandle
    gui_rgb: viser.GuiImageHandle
    gui_depth: viser.GuiImageHandle
    gui_frame_objects: viser.GuiButtonHandle
    gui_frustum: viser.GuiCheckboxHandle
    gui_rect_top: viser.GuiDropdownHandle  # how many CNN rectangles to draw
    gui_rect_predicted: viser.GuiImageHandle
    gui_rect_labeled: viser.GuiImageHandle
    gui_rect_legend: viser.GuiMarkdownHandle


class ScenePanel:
    """The Scene folder and the scene's 3D nodes of one client."""

    def __init__(self, client: viser.ClientHandle, dispatch: Dispatch, names: list[str], start: str) -> None:
        self.client = client
        gui = client.gui
        with gui.add_folder("Scene"):
            gui_scene = gui.add_dropdown("Scene", names, initial_value=start)
            gui_status = gui.add_markdown("")
            gui_filtered = gui.add_checkbox("Filtered depth", initial_value=True)
            gui_median = gui.add_checkbox("Median 7×7", initial_value=True)
            gui_fill = gui.add_dropdown("Hole fill", FILL_MODES, initial_value="far")
            gui_frame_objects = gui.add_button("Frame objects", hint="Move the camera back to the objects")
            gui_frustum = gui.add_checkbox(
                "Camera frustum", initial_value=False, hint="Show the sensor's frustum and its image"
            )
            blank = np.zeros((24, 32, 3), dtype=np.uint8)
            with gui.add_folder("Images", expand_by_default=False):
                gui_rgb = gui.add_image(blank, label="RGB")
                gui_depth = gui.add_image(blank, label="Depth (false colour)")
                gui_rect_top = gui.add_dropdown(
                    "CNN rectangles", TOP_OPTIONS, initial_value=TOP_OPTIONS[1], visible=False,
                    hint="How many of the CNN's rectangles to draw, best first",
                )
                gui_rect_predicted = gui.add_image(blank, label="CNN rectangles (predicted)", format="png",
                                                   visible=False)
                gui_rect_labeled = gui.add_image(blank, label="Labeled rectangles", format="png", visible=False)
                gui_rect_legend = gui.add_markdown("", visible=False)
        self.gui = SceneGui(
            gui_scene, gui_status, gui_filtered, gui_median, gui_fill, gui_rgb, gui_depth, gui_frame_objects,
            gui_frustum, gui_rect_top, gui_rect_predicted, gui_rect_labeled, gui_rect_legend,
        )
        self._panel_rgb: np.ndarray | None = None  # the colour image as the panel shows it
        self._panel_scale = 1.0  # panel px per scene px
        self._frustum: viser.CameraFrustumHandle | None = None
        self._style = ViewStyle()
        on_value(gui_scene, dispatch, lambda v: intents.OpenScene(v))
        on_press(gui_frame_objects, dispatch, lambda: intents.FrameObjects())
        on_value(gui_frustum, dispatch, lambda v: intents.SetShowFrustum(v))
        on_value(gui_filtered, dispatch, lambda v: intents.SetDepthFiltered(v))
        on_value(gui_median, dispatch, lambda v: intents.SetMedian(v))
        on_value(gui_fill, dispatch, lambda v: intents.SetFill(v))
        on_value(gui_rect_top, dispatch, lambda v: intents.SetRectTop(v))

    def render(self, state: ClientState, names: list[str] | None = None) -> None:
        """Set the controls from the state."""
        if names is not None:
            show_options(self.gui.gui_scene, names, state.scene_name or self.gui.gui_scene.value)
        elif state.scene_name is not None:
            show(self.gui.gui_scene, state.scene_name)
        view = state.depth_view
        show(self.gui.gui_filtered, view.filtered)
        show(self.gui.gui_median, view.median)
        show(self.gui.gui_fill, view.fill)
        show(self.gui.gui_frustum, state.show_frustum)
        show(self.gui.gui_rect_top, state.rect_top)
        if self._frustum is not None and self._frustum.visible != state.show_frustum:
            self._frustum.visible = state.show_frustum

    def _framing_style(self) -> ViewStyle:
        """The view style with the browser's own vertical field of view, once it has reported it."""
        try:
            fov = float(self.client.camera.fov)
        except (AssertionError, AttributeError, TypeError, ValueError):  # no camera message yet
            return self._style
        return dataclasses.replace(self._style, view_fov=fov) if 0.1 < fov < 3.0 else self._style

    def frame_objects(self, scene: Scene) -> None:
        """Move this client's camera to frame the scene's objects, from the sensor's side."""
        position, target = view_camera(scene, self._framing_style())
        self._move_camera(position, target)

    def frame_point(self, scene: Scene, target: np.ndarray, radius: float) -> None:
        """Move this client's camera to frame a sphere (e.g. the selected grasp), from the sensor's side."""
        position, look_at = framing_view(target, radius, scene.T_world_cam[:3, 3] - target, self._framing_style())
        self._move_camera(position, look_at)

    def _move_camera(self, position: np.ndarray, target: np.ndarray) -> None:
        camera = self.client.camera
        with self.client.atomic():
            camera.position = position
            camera.look_at = target
        self.client.flush()

    def show_scene(
        self, scene: Scene, depth: npt.NDArray[np.float32], style: ViewStyle, frame_camera: bool,
        show_frustum: bool = False,
    ) -> None:
        """Draw the scene with this depth; frame the objects when ``frame_camera``."""
        self._style = style
        if frame_camera:
            self._panel_rgb = downsize(scene.rgb)
            self._panel_scale = self._panel_rgb.shape[1] / scene.rgb.shape[1]
            self.gui.gui_rgb.image = self._panel_rgb
            self._hide_rectangles()  # a new scene: its candidates are still being planned
            self.frame_objects(scene)
        with self.client.atomic():
            self._frustum = draw_scene(self.client.scene, scene, depth, style, show_frustum)
        self.gui.gui_depth.image = downsize(depth_false_colour(depth))
        valid = float(np.isfinite(depth).mean())
        filtered = depth is not scene.depth
        n_objects = len(scene.objects)
        self.gui.gui_status.content = (
            f"**{md_text(scene.name)}** · {scene.shape[1]}×{scene.shape[0]} · valid depth {100 * valid:.1f} %"
            f"{' after filtering' if filtered else ' (raw)'} · {n_objects} object{'s' if n_objects != 1 else ''}"
        )
        self.client.flush()

    def show_rectangles(self, state: ClientState, folder: str | os.PathLike[str] | None) -> None:
        """Draw the CNN's rectangles (the best ``state.rect_top``, the selected one highlighted) and
        the labeled ones of the scene ``folder`` beside them; hidden unless the candidates are the CNN's."""
        grasps = state.grasps
        if grasps is None or grasps.planner != CNN_PLANNER or self._panel_rgb is None:
            self._hide_rectangles()
            return
        error = ""
        try:
            labeled = labeled_rectangles(folder)
        except (GraspLabError, OSError, ValueError) as exc:  # a malformed cpos/cneg file: say so, draw the rest
            logger.warning("labeled rectangles of %s: %s", folder, exc)
            text = str(exc).replace(f"{os.fspath(folder)}{os.sep}", "")  # the file's name, not the server's path
            labeled, error = None, f"\n\nLabeled rectangles not shown: {md_text(text)}"
        images = rectangle_images(self._panel_rgb, self._panel_scale, grasps.keys, state.ranked, state.selected,
                                  state.rect_top, labeled)
        gui = self.gui
        gui.gui_rect_predicted.image = images.predicted
        if images.labeled is not None:
            gui.gui_rect_labeled.image = images.labeled
        gui.gui_rect_legend.content = images.legend + error
        for handle, visible in ((gui.gui_rect_top, True), (gui.gui_rect_predicted, True),
                                (gui.gui_rect_labeled, images.labeled is not None), (gui.gui_rect_legend, True)):
            if handle.visible != visible:
                handle.visible = visible

    def _hide_rectangles(self) -> None:
        gui = self.gui
        for handle in (gui.gui_rect_top, gui.gui_rect_predicted, gui.gui_rect_labeled, gui.gui_rect_legend):
            if handle.visible:
                handle.visible = False
