"""Benchmark of the inspection view, in real headless Chromium against the real app (issue 6).

Issue 6, "Measured": three cases, each timed up to the websocket frame the browser
receives (Playwright's ``framereceived``), not up to pixels, and printed beside its
baseline, which is removing and re-adding the batched glyph node:

1. a colour-by change on 10,000 candidates, until the browser has the colours (≤ 60 ms);
2. selecting a candidate, until the inspector's content is sent (≤ 150 ms);
3. a scene load with planning (10,000 pairs), until the candidates are sent (≤ 2 s).

Method. The app (``app.server.GraspLabApp``) runs in this process, so the benchmark can
trigger the same paths from Python and build the baseline on the session's own nodes.
``benchmarks/ws_timing.py`` records every websocket frame with the ``perf_counter`` at which
Playwright's event reached Python, and decodes viser's frames (zstd + msgpack) to find the
one that carries the update:

- colour update: a ``SceneNodeUpdateMessage`` of ``/candidates/glyphs`` with
  ``batched_colors``; baseline: the frame with the new ``BatchedMeshesMessage``;
- inspector: the last frame, before 0.4 s of silence, that updates an element of the
  inspector panel (summary, table, pair image, plots);
- scene load: the frame with the new ``BatchedMeshesMessage``.

A case driven from the browser starts at the ``framesent`` of the browser's own message
(the dropdown's or button's ``GuiUpdateMessage``, the ``SceneNodeClickMessage``), so it
leaves out the time SwiftShader keeps the page's main thread busy before it sends; that
wait (mouse down → message sent) is printed on its own for the canvas click. A case
driven from Python starts just before the call. Both ends carry the driver's relay delay
(an upper bound); the server's own send time (``timestampSec``, same clock) is printed too.

The canvas click is aimed: the camera is moved close behind a candidate's glyph finger,
the finger's centre is projected with the client's camera (position, orientation, vertical fov,
image size) to a pixel of the canvas, and a real mouse click is sent there. The hits
(the app selected that candidate) are counted.

Drawing: the cloud is decimated (``--max-points``, default 20,000), glyphs cast no
shadows, and the camera looks away from the scene except during the canvas clicks
(viser does not frustum-cull batched meshes, so the glyphs' vertex work remains).

Run: ``.venv/bin/python benchmarks/bench_ui.py [--reps N]`` (about 2 minutes).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/app helpers
sys.path.insert(0, str(Path(__file__).resolve().parent))  # ws_timing

from ws_timing import Frame, FrameLog, carrying, carrying_any_uuid

import app.plots as app_plots
from app import intents
from app.candidates_view import (
    CANDIDATES_NODE,
    HIGHLIGHT,
    GlyphStyle,
    add_candidates,
    glyph_mesh,
    instance_scales,
    linear_colors,
)
from app.scene_view import ViewStyle
from app.server import GraspLabApp, PlannerDefaults, ServeConfig
from app.view_model import candidate_colors
from tests.app.browser import CHROMIUM_ARGS, chromium_path, free_port
from tests.app.ui import LOAD_TIMEOUT_MS, wait_for_count

SCENE = "pile_000"  # a shipped pile: 10,000 sampled pairs give 10,000 candidates
LOAD_SCENES = ("pile_001", "packed_001", "pile_002", "packed_002")  # opened once each: cold
SAMPLE = 10_000  # pairs, seed 001 §3.3.2
MAX_POINTS = 20_000  # cloud points sent (VISER_NOTES: ≤ 50k for SwiftShader)
VIEWPORT = {"width": 1280, "height": 800}
# Cycled, plus features. With the heuristic ranker, score and quality give equal colours,
# and an equal assignment sends nothing: options that would not change the colours are skipped.
COLOR_OPTIONS = ("label", "prefilter", "quality", "score")
N_FEATURE_OPTIONS = 6  # feature names added to the cycle
TARGETS_MS = {"colour": 60.0, "select": 150.0, "scene": 2000.0}  # issue 6, "Measured"
FRAME_TIMEOUT_S = 60.0  # s, for one awaited frame on a loaded 2-core machine
QUIET_S = 0.4  # s without server frames: an update has been sent completely
SETTLE_TIMEOUT_S = 30.0
AWAY_DISTANCE = 1.5  # m, the camera is put this far from the scene, looking away from it
CLICK_DISTANCE = 0.08  # m, camera distance behind the aimed glyph's origin
CLICK_TILT = 0.35  # sideways tilt of the view direction (avoids looking straight along up)
CLICK_TARGETS = 2  # aimed clicks (the best candidates by score that no other glyph hides)
CLICK_SEARCH = 50  # candidates searched for such targets
BOX_VERTICES = 8  # trimesh.creation.box: the glyph mesh is such boxes, concatenated
VIEW_ONLY = "View only"  # the sign-in modal's button that skips labeling
SIGN_IN_WAIT_MS = 20_000  # ms to wait for the sign-in modal (drawing delays it by seconds)
CLICK_BUDGET_S = 45.0  # s, no new aimed click after this (SwiftShader frames take seconds)
CANVAS_BOX_JS = """() => {
  const c = [...document.querySelectorAll('canvas')].sort((a, b) => b.width * b.height - a.width * a.height)[0];
  const r = c.getBoundingClientRect();
  return {x: r.x, y: r.y, width: r.width, height: r.height};
}"""
ANIMATION_FRAME_JS = "() => new Promise(resolve => requestAnimationFrame(() => resolve(0)))"


@dataclass
class Series:
    """Repeated measurements of one quantity, in seconds."""

    label: str
    values: list[float] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)  # bytes of the frame that carried it

    def add(self, seconds: float, size: int | None = None) -> None:
        self.values.append(seconds)
        if size is not None:
            self.sizes.append(size)

    @property
    def median(self) -> float:
        return statistics.median(self.values) if self.values else float("nan")

    def describe(self, unit: float = 1e3, suffix: str = "ms") -> str:
        if not self.values:
            return f"{self.label}: no measurements"
        spread = f"{min(self.values) * unit:.1f}–{max(self.values) * unit:.1f}"
        size = f", {int(statistics.median(self.sizes)):,} B" if self.sizes else ""
        return (
            f"{self.label}: {self.median * unit:.1f} {suffix} median "
            f"(n={len(self.values)}, {spread}{size})"
        )


def load_line() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} CPUs"


def uuid_of(handle: object) -> str:
    """The GUI element's uuid (what viser's messages carry)."""
    return handle._impl.uuid  # type: ignore[attr-defined]


def rotation_of(wxyz: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(3, 3) rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(wxyz, dtype=np.float64) / np.linalg.norm(wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def project(camera: object, point_world: npt.NDArray[np.float64]) -> tuple[float, float] | None:
    """Pixel (u, v) of a world point in a viser client's camera (OpenCV axes), or None behind."""
    R_world_cam = rotation_of(camera.wxyz)  # type: ignore[attr-defined]
    p_cam = R_world_cam.T @ (np.asarray(point_world) - np.asarray(camera.position))  # type: ignore[attr-defined]
    if p_cam[2] <= 0:
        return None
    height, width = camera.image_height, camera.image_width  # type: ignore[attr-defined]
    focal = (height / 2.0) / np.tan(camera.fov / 2.0)  # type: ignore[attr-defined]
    return width / 2.0 + focal * p_cam[0] / p_cam[2], height / 2.0 + focal * p_cam[1] / p_cam[2]


def first_glyph_hit(
    grasps: object, origin: npt.NDArray[np.float64], direction: npt.NDArray[np.float64],
    drawn: npt.NDArray[np.bool_] | None = None,
) -> int | None:
    """The oracle of a click: the index of the glyph a ray hits first (slab test), or None.

    Every glyph is the app's own mesh (``glyph_mesh``: boxes of 8 vertices each in a
    unit-width frame), placed like viser places an instance: ``position + R (scale * v)``
    with the app's per-instance scales (y = width; a glyph not drawn has scale 0).

    Args:
        grasps: the shown GraspSet.
        origin: (3,) m, the camera position.
        direction: (3,) the ray direction through the clicked pixel.
        drawn: (N,) bool, the glyphs drawn (None: all).
    """
    vertices, _ = glyph_mesh()
    boxes = vertices.reshape(-1, BOX_VERTICES, 3)
    lo, hi = boxes.min(axis=1), boxes.max(axis=1)  # (B, 3) each, in the unit-width frame
    visible = np.ones(len(grasps), dtype=bool) if drawn is None else np.asarray(drawn, dtype=bool)
    scales = instance_scales(grasps, np.ones(len(grasps), dtype=bool)).astype(np.float64)  # (N, 3); hidden: masked below
    R = grasps.T_world_grasp[:, :3, :3]  # (N, 3, 3)
    t = grasps.T_world_grasp[:, :3, 3]  # (N, 3)
    o_local = np.einsum("nji,nj->ni", R, origin - t) / scales  # (N, 3)
    d_local = np.einsum("nji,j->ni", R, direction) / scales
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = (lo[None] - o_local[:, None]) / d_local[:, None]  # (N, B, 3)
        t_hi = (hi[None] - o_local[:, None]) / d_local[:, None]
    t_near = np.nanmax(np.minimum(t_lo, t_hi), axis=2)  # (N, B)
    t_far = np.nanmin(np.maximum(t_lo, t_hi), axis=2)
    hit = (t_near <= t_far) & (t_far > 0) & visible[:, None]
    if not hit.any():
        return None
    distance = np.where(hit, np.maximum(t_near, 0.0), np.inf).min(axis=1)
    return int(np.argmin(distance))


class Bench:
    """The app, one Chromium page on it, the frame log, and the measurements."""

    def __init__(self, app: GraspLabApp, page: object, log: FrameLog, calls: dict[str, list[Call]]) -> None:
        self.app = app
        self.page = page
        self.log = log
        self.session = next(iter(app.sessions.values()))
        self.controller = self.session  # its state, panels and handlers
        self.panel = self.session.inspection  # the planner/colour/filter/selection widgets
        self.client = self.session.client
        inspector = self.session.inspector
        self.inspector_uuids = {
            uuid_of(inspector.gui_summary), uuid_of(inspector.gui_features),
            uuid_of(inspector.gui_pair_image),
        }
        self.series: dict[str, Series] = {}
        self.calls = {**calls, "select": timed_calls(self.session, "_select")}

    def s(self, key: str, label: str) -> Series:
        return self.series.setdefault(key, Series(label))

    # ------------------------------------------------------------------ helpers

    def wait(self, predicate: Callable[[Frame], bool], since: int) -> Frame:
        return self.log.wait_for(self.page, predicate, since, FRAME_TIMEOUT_S)

    def settle(self) -> None:
        self.log.wait_quiet(self.page, QUIET_S, SETTLE_TIMEOUT_S)

    def look_away(self) -> None:
        """Put the camera beside the scene, looking horizontally away from it."""
        grasps = self.controller.state.grasps
        centre = grasps.T_world_grasp[:, :3, 3].mean(axis=0)
        position = centre + np.array([AWAY_DISTANCE, 0.0, 0.0])
        self.client.camera.position = position
        self.client.camera.look_at = position + np.array([AWAY_DISTANCE, 0.0, 0.0])
        self.client.flush()
        self.settle()

    def inspector_frames(self, since: int, path: str | None, n_before: int) -> tuple[Frame, Frame]:
        """First and last server frame since ``since`` that update the inspector.

        Also records the server side of the selection that filled it (``path`` names the
        trigger; ``n_before`` is the number of select() calls before it): select() in all,
        and its explain() and plot-building parts.
        """
        uuids = self.inspector_uuids | {uuid_of(p) for p in self.session.inspector.gui_plots}
        predicate = carrying_any_uuid(uuids)
        first = self.wait(predicate, since)
        self.settle()
        last = self.log.find(predicate, since)[-1]
        if path is not None and len(self.calls["select"]) > n_before:
            select = self.calls["select"][-1]
            self.s(f"srv_select_{path}", f"server select() [{path}], wall").add(select.wall)
            self.s(f"srv_select_{path}_cpu", f"server select() [{path}], CPU").add(select.cpu)
            self.s("srv_explain", "  of which explain(), wall").add(self.calls["explain"][-1].wall)
            self.s("srv_figures", "  of which explanation_figures(), wall").add(self.calls["figures"][-1].wall)
        return first, last

    def rebuild_glyphs(self, colors: npt.NDArray[np.uint8]) -> None:
        """The baseline: remove the batched node and add it again (in one atomic frame)."""
        layer, state = self.session.candidates, self.session.state
        with self.client.atomic():
            layer.glyphs.remove()
            layer.glyphs = add_candidates(self.client.scene, state.grasps, colors, state.mask)
            layer._bind_click(layer.glyphs)
        self.client.flush()

    # ------------------------------------------------------------------ 1. colour-by

    def colour_by(self, reps: int) -> None:
        controller = self.controller
        grasps = controller.state.grasps
        options = [*COLOR_OPTIONS, *grasps.feature_names[:N_FEATURE_OPTIONS]]
        color_uuid = uuid_of(self.panel.gui.gui_color_by)
        update = carrying(False, type="SceneNodeUpdateMessage", name=CANDIDATES_NODE, update="batched_colors")
        created = carrying(False, type="BatchedMeshesMessage", name=CANDIDATES_NODE)
        cycle = iter(options * (3 * reps))

        def colours(option: str) -> npt.NDArray[np.uint8]:
            return candidate_colors(grasps, controller.state.labels, option, self.app.services.units)[0]

        def next_option() -> str:
            """The next option whose colours differ from those shown (equal ones send nothing).

            The node holds the colours linearised (``linear_colors``), so they are compared so.
            """
            shown = np.asarray(controller.candidates.glyphs.batched_colors)
            while True:
                option = next(cycle)
                if option != controller.state.color_by and not np.array_equal(linear_colors(colours(option)), shown):
                    return option

        for _ in range(reps):
            # (a) from the browser: the dropdown's message sent → the colours received
            option = next_option()
            since = self.log.mark()
            choose(self.page, "Colour by", option)
            sent = self.wait(carrying(True, type="GuiUpdateMessage", uuid=color_uuid), since)
            frame = self.wait(update, since)
            self.s("colour_ui", "browser dropdown → colours received").add(frame.t - sent.t, frame.size)
            self.settle()

            # (b) from Python: the same intent the dropdown sends, applied under the session's lock
            option = next_option()
            since = self.log.mark()
            t0 = time.perf_counter()
            with controller._lock:
                controller.on_set_color_by(intents.SetColorBy(option))
            t1 = time.perf_counter()
            frame = self.wait(update, since)
            self.s("colour_py", "Python colour-by → colours received").add(frame.t - t0, frame.size)
            self.s("colour_py_sent", "Python colour-by → frame sent (server)").add(frame.server_time - t0)
            self.s("colour_py_call", "server call (callback incl. legend)").add(t1 - t0)
            self.settle()

            # (c) baseline: remove and re-add the batched node with the new colours
            colors = colours(next_option())
            since = self.log.mark()
            t0 = time.perf_counter()
            self.rebuild_glyphs(colors)
            t1 = time.perf_counter()
            frame = self.wait(created, since)
            self.s("colour_base", "baseline remove+re-add → node received").add(frame.t - t0, frame.size)
            self.s("colour_base_sent", "baseline → frame sent (server)").add(frame.server_time - t0)
            self.s("colour_base_call", "baseline server call").add(t1 - t0)
            self.settle()

    # ------------------------------------------------------------------ 2. selection

    def select_next(self, reps: int) -> None:
        next_uuid = uuid_of(self.panel.gui.gui_next)
        # Warm-up: the first selection creates the plots and ships plotly.js (~1.7 MB).
        since = self.log.mark()
        click(self.page, "Next")
        sent = self.wait(carrying(True, uuid=next_uuid), since)
        _, last = self.inspector_frames(self.log.index_of(sent), None, 0)
        self.s("select_first", "first selection ever (creates plots, plotly.js)").add(last.t - sent.t)
        for _ in range(reps):
            since, n_before = self.log.mark(), len(self.calls["select"])
            click(self.page, "Next")
            sent = self.wait(carrying(True, uuid=next_uuid), since)
            first, last = self.inspector_frames(self.log.index_of(sent), "next", n_before)
            self.s("select_ui", "browser Next → inspector received (last frame)").add(last.t - sent.t)
            self.s("select_ui_first", "browser Next → first inspector frame").add(first.t - sent.t)

    def select_python(self, reps: int) -> None:
        controller = self.controller
        grasps = controller.state.grasps
        order = grasps.order()
        created = carrying(False, type="BatchedMeshesMessage", name=CANDIDATES_NODE)
        colors, _ = candidate_colors(
            grasps, controller.state.labels, controller.state.color_by, self.app.services.units
        )
        for rep in range(reps):
            index = int(order[2 * rep + 20])
            since, n_before = self.log.mark(), len(self.calls["select"])
            t0 = time.perf_counter()
            with controller._lock:
                controller._select(index)
            t1 = time.perf_counter()
            _, last = self.inspector_frames(since, "python", n_before)
            self.s("select_py", "Python select → inspector received").add(last.t - t0)
            self.s("select_py_sent", "Python select → last frame sent (server)").add(last.server_time - t0)
            self.s("select_py_call", "server call select()").add(t1 - t0)

            # baseline: highlight by rebuilding the batched node, then fill the inspector
            index = int(order[2 * rep + 21])
            highlighted = colors.copy()
            highlighted[index] = HIGHLIGHT
            since, n_before = self.log.mark(), len(self.calls["select"])
            t0 = time.perf_counter()
            self.rebuild_glyphs(highlighted)
            with controller._lock:
                controller._select(index)
            _, last = self.inspector_frames(since, "baseline", n_before)
            node = self.log.find(created, since)[0]
            self.s("select_base", "baseline select + remove/re-add → all received").add(
                max(last.t, node.t) - t0
            )

    def select_canvas(self, targets: int) -> None:
        """Real mouse clicks on a glyph finger's centre, projected with the client's camera."""
        controller = self.controller
        grasps = controller.state.grasps
        style = GlyphStyle()
        drawn = self.session._drawn  # the glyphs drawn (the density control); the others have scale 0
        box = self.page.evaluate(CANVAS_BOX_JS)  # the viewer's canvas (the largest one)
        deadline = time.perf_counter() + CLICK_BUDGET_S
        clicked = carrying(True, type="SceneNodeClickMessage")
        self.click_counts = {"aimed": 0, "clicked a glyph": 0, "selected the aimed one": 0,
                             "selected the first glyph on the ray (oracle)": 0}
        counts = list(self.click_counts)
        def aim(index: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
            """(camera position, finger centre) for a view close behind the glyph's first finger
            (the glyphs have no palm since issue 13 §3; a finger is the largest part)."""
            T = grasps.T_world_grasp[index]
            y = -(0.5 + style.finger_frac / 2.0) * float(grasps.width[index])
            target = (T @ np.array([0.0, y, -style.finger_length / 2.0, 1.0]))[:3]
            view = T[:3, 2] + CLICK_TILT * T[:3, 0]
            return target - CLICK_DISTANCE * view / np.linalg.norm(view), target

        # The best candidates whose target is not hidden behind an overlapping glyph.
        aimed = [i for i in grasps.order()[:CLICK_SEARCH].tolist()
                 if first_glyph_hit(grasps, aim(i)[0], aim(i)[1] - aim(i)[0], drawn) == i][:targets]
        for index in aimed:
            if time.perf_counter() > deadline:
                break
            position, target = aim(index)
            self.client.camera.position = position
            self.client.camera.look_at = target
            self.client.flush()
            # three.js updates the camera's matrices when it draws, and the raycast uses them:
            # wait for one drawn frame (seconds to a minute close up under SwiftShader).
            self.page.evaluate(ANIMATION_FRAME_JS)
            pixel = project(self.client.camera, target)
            if pixel is None:
                continue
            x = box["x"] + pixel[0] * box["width"] / self.client.camera.image_width
            y = box["y"] + pixel[1] * box["height"] / self.client.camera.image_height
            since, n_before = self.log.mark(), len(self.calls["select"])
            self.click_counts[counts[0]] += 1
            t_mouse = time.perf_counter()
            self.page.mouse.click(x, y)
            try:
                sent = self.log.wait_for(self.page, clicked, since, FRAME_TIMEOUT_S / 4)
            except TimeoutError:
                continue  # the ray hit nothing clickable
            self.click_counts[counts[1]] += 1
            self.s("click_wait", "mouse click → click message sent (main thread)").add(sent.t - t_mouse)
            _, last = self.inspector_frames(self.log.index_of(sent), "click", n_before)
            self.s("click_ui", "canvas click sent → inspector received").add(last.t - sent.t)
            selected = controller.state.selected
            if selected == index:
                self.click_counts[counts[2]] += 1
            origin = np.asarray(self.client.camera.position, dtype=np.float64)
            if selected is not None and selected == first_glyph_hit(grasps, origin, target - origin, drawn):
                self.click_counts[counts[3]] += 1
        self.look_away()

    # ------------------------------------------------------------------ 3. scene load

    def scene_load(self, scenes: tuple[str, ...]) -> None:
        plan_calls, rank_calls = self.calls["plan"], self.calls["rank"]
        scene_uuid = uuid_of(self.session.scene_panel.gui.gui_scene)
        created = carrying(False, type="BatchedMeshesMessage", name=CANDIDATES_NODE)
        for name in scenes:
            plans_before, ranks_before = len(plan_calls), len(rank_calls)
            since = self.log.mark()
            choose(self.page, "Scene", name)
            sent = self.wait(carrying(True, type="GuiUpdateMessage", uuid=scene_uuid), since)
            frame = self.wait(created, since)
            self.s("scene_ui", "browser Scene → candidates received").add(frame.t - sent.t, frame.size)
            planned, ranked = plan_calls[plans_before], rank_calls[ranks_before]
            self.s("scene_plan", "planning (services.plan), wall").add(planned.wall)
            self.s("scene_plan_cpu", "planning, CPU time of its thread").add(planned.cpu)
            self.s("scene_rank", "ranking").add(ranked.wall)
            self.s("scene_before", "message sent → planning starts (scene load, depth, cloud)").add(
                planned.start - sent.t
            )
            self.s("scene_after", "planning and ranking done → candidates received").add(frame.t - ranked.end)
            self.settle()
            self.look_away()


def choose(page: object, label: str, option: str) -> None:
    """Pick ``option`` in the viser dropdown labelled ``label`` (like tests/app/ui.py's).

    ``force=True`` skips Playwright's stability check, which waits for two animation frames
    with the element unmoved: SwiftShader frames take seconds here, and the check alone
    outlasted 30 s under load. The start of a timing is the browser's message, not this call.
    """
    page.get_by_label(label, exact=True).first.click(force=True)  # type: ignore[attr-defined]
    page.get_by_role("option", name=option, exact=True).click(force=True)  # type: ignore[attr-defined]


def click(page: object, name: str) -> None:
    """Press the button called ``name`` (forced, see :func:`choose`)."""
    page.get_by_role("button", name=name, exact=True).click(force=True)  # type: ignore[attr-defined]


def dismiss_sign_in(page: object) -> None:
    """Answer the labeling panel's sign-in modal (when the app shows one) with "View only"."""
    button = page.get_by_role("button", name=VIEW_ONLY, exact=True)  # type: ignore[attr-defined]
    try:
        button.wait_for(timeout=SIGN_IN_WAIT_MS)
    except Exception:  # no modal: nothing to dismiss
        return
    button.click(force=True)
    button.wait_for(state="detached", timeout=LOAD_TIMEOUT_MS)


@dataclass(frozen=True)
class Call:
    """One timed call: wall-clock start and end (perf_counter) and the calling thread's CPU time."""

    start: float  # s
    end: float  # s
    cpu: float  # s, time.thread_time() spent (excludes waiting for a CPU on a loaded machine)

    @property
    def wall(self) -> float:
        return self.end - self.start


def timed_calls(obj: object, attribute: str) -> list[Call]:
    """Record every call of ``obj.attribute`` (a timing wrapper; behaviour is unchanged)."""
    calls: list[Call] = []
    original = getattr(obj, attribute)

    def wrapper(*args, **kwargs):
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            return original(*args, **kwargs)
        finally:
            calls.append(Call(start, time.perf_counter(), time.thread_time() - cpu))

    setattr(obj, attribute, wrapper)
    return calls


def report(bench: Bench, load_before: str) -> None:
    s = bench.series

    def med(key: str) -> float:
        return s[key].median if key in s else float("nan")

    print(f"\nCPU: os.cpu_count() = {os.cpu_count()}; before: {load_before}; after: {load_line()}")
    print("Times are wall-clock on a shared machine (other agents use the CPU).\n")
    for key, item in s.items():
        seconds = key.startswith("scene") or key == "page_load"
        print(f"  [{key}] {item.describe(1.0 if seconds else 1e3, 's' if seconds else 'ms')}")
    counts = getattr(bench, "click_counts", {})
    print("  aimed canvas clicks: " + ", ".join(f"{name} {n}" for name, n in counts.items()))

    rows = [
        ("colour-by, 10k (browser)", med("colour_ui") * 1e3, med("colour_base") * 1e3, TARGETS_MS["colour"], "ms"),
        ("colour-by, 10k (Python)", med("colour_py") * 1e3, med("colour_base") * 1e3, TARGETS_MS["colour"], "ms"),
        ("select: Next (browser)", med("select_ui") * 1e3, med("select_base") * 1e3, TARGETS_MS["select"], "ms"),
        ("select: canvas click", med("click_ui") * 1e3, med("select_base") * 1e3, TARGETS_MS["select"], "ms"),
        ("select (Python)", med("select_py") * 1e3, med("select_base") * 1e3, TARGETS_MS["select"], "ms"),
        ("scene load + plan 10k", med("scene_ui") * 1e3, float("nan"), TARGETS_MS["scene"], "ms"),
    ]
    print(f"\n{'case':<28}{'median':>10}{'baseline':>11}{'ratio':>8}{'target':>9}")
    for name, value, baseline, target, unit in rows:
        ratio = baseline / value if np.isfinite(baseline) and value > 0 else float("nan")
        base = f"{baseline:.1f}" if np.isfinite(baseline) else "—"
        ratio_text = f"{ratio:.2f}×" if np.isfinite(ratio) else "—"
        if not np.isfinite(value):
            print(f"{name:<28}{'—':>10}  (not measured)")
            continue
        verdict = "ok" if value <= target else "OVER"
        print(f"{name:<28}{value:>8.1f}{unit}{base:>9}{unit if np.isfinite(baseline) else '  '}"
              f"{ratio_text:>8}{target:>7.0f}{unit} {verdict}")
    print("baseline = the same update done by removing and re-adding the batched glyph node "
          "(for selection: select + re-add the node to highlight); ratio = baseline / figure.")
    print("scene load has no remove/re-add alternative (new geometry must be sent); its "
          "planning share is listed above (scene_plan).")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=5, help="repetitions per case")
    parser.add_argument("--scene", default=SCENE)
    parser.add_argument("--sample", type=int, default=SAMPLE)
    parser.add_argument("--max-points", type=int, default=MAX_POINTS)
    parser.add_argument("--scene-loads", type=int, default=3, help=f"at most {len(LOAD_SCENES)}")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    load_before = load_line()
    print(f"bench_ui: os.cpu_count() = {os.cpu_count()}, {load_before}", flush=True)
    t_start = time.perf_counter()
    config = ServeConfig(
        scene=args.scene, port=free_port(), style=ViewStyle(max_points=args.max_points),
        planner=PlannerDefaults(sample_size=args.sample, seed=0),
    )
    app = GraspLabApp(config)
    calls = {name: timed_calls(app.services, name) for name in ("plan", "rank", "explain")}
    calls["figures"] = timed_calls(app_plots, "explanation_figures")
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport=VIEWPORT)
                page.set_default_timeout(LOAD_TIMEOUT_MS)
                log = FrameLog(page)
                t0 = time.perf_counter()
                page.goto(f"http://127.0.0.1:{app.port}")
                first = log.wait_for(
                    page, carrying(False, type="BatchedMeshesMessage", name=CANDIDATES_NODE), 0,
                    LOAD_TIMEOUT_MS / 1e3,
                )
                page_load = first.t - t0
                session = next(iter(app.sessions.values()))
                total = len(session.state.grasps)
                wait_for_count(page, total, total)
                dismiss_sign_in(page)
                print(f"page load → {total:,} candidates received: {page_load:.2f} s "
                      f"({first.size:,} B)", flush=True)
                bench = Bench(app, page, log, calls)
                bench.s("page_load", "page load (goto → candidates received, incl. planning)").add(page_load)
                bench.look_away()
                steps = (
                    ("colour-by", lambda: bench.colour_by(args.reps)),
                    ("selection by Next", lambda: bench.select_next(args.reps)),
                    ("selection from Python", lambda: bench.select_python(args.reps)),
                    ("scene loads", lambda: bench.scene_load(LOAD_SCENES[: args.scene_loads])),
                    ("aimed canvas clicks", lambda: bench.select_canvas(CLICK_TARGETS)),
                )
                for name, step in steps:
                    try:
                        step()
                    except Exception as exc:  # report what was measured so far
                        print(f"{name} FAILED: {type(exc).__name__}: {exc}", flush=True)
                        continue
                    print(f"{name} done at {time.perf_counter() - t_start:.0f} s; {load_line()}", flush=True)
                report(bench, load_before)
            finally:
                browser.close()
    finally:
        app.server.stop()
    print(f"\ntotal runtime {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
