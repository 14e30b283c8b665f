"""The CNN's rectangles on the Images panel (issue 16 §4), end to end: a real GraspLab server and a
bare websocket client that decodes the images the server sends.

The scene is a copy of ``single_000`` whose folder carries labeled rectangles (``cpos.txt`` /
``cneg.txt``): the CNN's own top-1 as the positive, so the legend must call the top-1 correct.
"""

from __future__ import annotations

import contextlib
import io
import shutil
from typing import Any

import numpy as np
import pytest

from app.rect_overlay import NEGATIVE_FILE, POSITIVE_FILE, RectStyle
from core.cnn.cornell import write_rectangles
from core.cnn.planner import rectangles_from_keys
from core.cnn.rectangles import Rectangles
from core.scene_io import static_scenes_dir
from tests.app.raw_client import RawViserClient, connect, run_async

PREDICTED, LABELED = "CNN rectangles (predicted)", "Labeled rectangles"
PANEL_SCALE = 320 / 640  # the panel's image width over single_000's


class ImageClient(RawViserClient):
    """A raw client that also keeps the last image and visibility the server sent per image label."""

    def __init__(self, url: str) -> None:
        super().__init__(url)
        self.image_labels: dict[str, str] = {}  # uuid -> label
        self.images: dict[str, bytes] = {}  # label -> PNG/JPEG bytes
        self.visible: dict[str, bool] = {}  # label -> visible

    def _read(self, message: dict[str, Any]) -> None:
        super()._read(message)
        props, uuid = message.get("props"), message.get("uuid")
        if message.get("type") == "GuiImageMessage" and isinstance(props, dict):
            label = str(props.get("label"))
            self.image_labels[uuid] = label
            self.images[label] = props["_data"]
            self.visible[label] = bool(props.get("visible", True))
        elif message.get("type") == "GuiUpdateMessage" and uuid in self.image_labels:
            label, updates = self.image_labels[uuid], message.get("updates", {})
            if "_data" in updates:
                self.images[label] = updates["_data"]
            if "visible" in updates:
                self.visible[label] = bool(updates["visible"])

    def image(self, label: str) -> np.ndarray:
        from PIL import Image

        return np.asarray(Image.open(io.BytesIO(self.images[label])).convert("RGB"))


def colour_near(image: np.ndarray, uv: np.ndarray, colour, radius: int = 1) -> bool:
    """Whether a pixel within ``radius`` of ``uv`` (rounded) has exactly ``colour``."""
    u, v = np.rint(uv).astype(int)
    patch = image[max(0, v - radius): v + radius + 1, max(0, u - radius): u + radius + 1]
    return bool(np.any(np.all(patch == np.asarray(colour, dtype=np.uint8), axis=-1)))


@pytest.fixture(scope="module")
def labeled_scenes(tmp_path_factory):
    """A scenes folder with single_000 and its labeled rectangles: the CNN's top-1 (positive), one negative."""
    from core.planners import get_planner
    from core.scene_io import load_any

    folder = tmp_path_factory.mktemp("scenes")
    scene_dir = folder / "single_000"
    shutil.copytree(static_scenes_dir() / "single_000", scene_dir)
    grasps = get_planner("cnn").plan(load_any(scene_dir))
    top1 = str(grasps.keys[grasps.order()[0]])
    write_rectangles(scene_dir / POSITIVE_FILE, rectangles_from_keys([top1]))
    write_rectangles(scene_dir / NEGATIVE_FILE, Rectangles(np.array([[100.0, 100.0]]), np.array([0.3]),
                                                           np.array([60.0]), np.array([20.0])))
    return folder, top1


def app_on(scenes_dir, tmp_path):
    """A real in-process server on ``scenes_dir``'s ``single_000``, its store in ``tmp_path``."""
    from app.config import PlannerDefaults, ServeConfig
    from app.scene_view import ViewStyle
    from app.server import GraspLabApp
    from tests.app.browser import free_port

    return GraspLabApp(ServeConfig(
        scene="single_000", scenes_dir=scenes_dir, port=free_port(), db=tmp_path / "labels.sqlite",
        style=ViewStyle(max_points=3000), planner=PlannerDefaults(sample_size=100),
    ))


def test_the_images_panel_draws_the_cnn_rectangles_beside_the_labeled_ones(labeled_scenes, tmp_path) -> None:

    folder, top1 = labeled_scenes
    style = RectStyle()
    app = app_on(folder, tmp_path)

    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            client, session = await connect(app, stack, client_class=ImageClient)
            assert not client.visible.get(PREDICTED, False)  # edge pairs: no rectangles
            await client.update("Planner", "cnn")
            await client.wait_until(lambda: session.state.grasps.planner == "cnn" and client.visible.get(PREDICTED))
            await client.wait_until(lambda: client.visible.get(LABELED, False))
            top = rectangles_from_keys([top1]).corners()[0] * PANEL_SCALE  # (4, 2) panel px
            predicted = client.image(PREDICTED)
            assert predicted.shape[1] == 320
            assert all(colour_near(predicted, corner, style.predicted) for corner in top)
            labeled = client.image(LABELED)
            assert all(colour_near(labeled, corner, style.positive) for corner in top)
            assert not np.any(np.all(labeled == style.predicted, axis=-1))  # the labeled image has no prediction
            legend = next(c for c in client.contents.values() if c.startswith("**CNN rectangles**"))
            assert "Top-1 is **correct**" in legend and "1 graspable" in legend and "1 not" in legend

            # select the top-1 by its key: its rectangle turns magenta
            await client.update("Key", top1)
            await client.update("Jump to key", True)
            await client.wait_until(lambda: session.state.selected is not None
                                    and colour_near(client.image(PREDICTED), top[0], style.selected))
            assert all(colour_near(client.image(PREDICTED), corner, style.selected) for corner in top)

            # how many: offered values are applied, anything else is refused and the state kept
            before = np.all(client.image(PREDICTED) == style.predicted, axis=-1).sum()
            await client.update("CNN rectangles", "top 20")
            await client.wait_until(lambda: np.all(client.image(PREDICTED) == style.predicted, axis=-1).sum() > before)
            assert session.state.rect_top == "top 20"
            for bad in ("top 1000", 5, None, ["top 1"]):
                n = len(client.notifications)
                await client.update("CNN rectangles", bad)
                await client.wait_until(lambda n=n: len(client.notifications) > n)
                assert client.notifications[-1][0] == "Not applied" and "CNN rectangles" in client.notifications[-1][1]
                assert session.state.rect_top == "top 20"

            # another planner: the rectangles go
            await client.update("Planner", "centre_point")
            await client.wait_until(lambda: session.state.grasps.planner == "centre_point"
                                    and not client.visible.get(PREDICTED) and not client.visible.get(LABELED))

    try:
        run_async(run)
    finally:
        app.close()


def test_a_malformed_labeled_file_is_reported_in_the_legend_and_the_prediction_still_drawn(labeled_scenes, tmp_path) -> None:

    folder, _ = labeled_scenes
    broken = tmp_path / "scenes"
    shutil.copytree(folder / "single_000", broken / "single_000")
    (broken / "single_000" / POSITIVE_FILE).write_text("10 10\n20 twenty\n")
    app = app_on(broken, tmp_path)

    async def run() -> None:
        async with contextlib.AsyncExitStack() as stack:
            client, _ = await connect(app, stack, client_class=ImageClient)
            await client.update("Planner", "cnn")
            await client.wait_until(lambda: client.visible.get(PREDICTED, False))
            await client.wait_until(lambda: any("not shown" in c for c in client.contents.values()))
            legend = next(c for c in client.contents.values() if "not shown" in c)
            assert legend.count("cpos") == 1 and "line 2" in legend and "twenty" in legend
            assert "scenes" not in legend  # the file's name, not the server's path
            assert not client.visible.get(LABELED, False)

    try:
        run_async(run)
    finally:
        app.close()
