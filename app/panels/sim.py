"""The Simulation panel: "Run in sim" (Space) on the selected candidate, then the replay with
play/pause, a scrub slider, a speed control and the outcome as a banner."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import viser

from app import intents
from app.markup import md_text
from app.replay import ReplayPlayer
from app.state import SIM_MODES, SPEEDS, ClientState
from app.widgets import Dispatch, on_press, on_value, show

if TYPE_CHECKING:
    from sim.execute import GraspOutcome


@dataclass
class SimGui:
    """Handles of the simulation panel."""

    gui_mode: viser.GuiDropdownHandle
    gui_store: viser.GuiCheckboxHandle
    gui_run: viser.GuiButtonHandle
    gui_progress: viser.GuiProgressBarHandle
    gui_banner: viser.GuiMarkdownHandle
    gui_play: viser.GuiButtonHandle
    gui_frame: viser.GuiSliderHandle
    gui_speed: viser.GuiDropdownHandle
    gui_clear: viser.GuiButtonHandle


def outcome_banner(success: bool, sentence: str, key: str | None, mode: str) -> str:
    """The banner of an outcome, e.g. "Success: Lifted obj_1 by 15 cm. · arm mode · `edge:…`"."""
    verdict = '<span style="color:#2ca02c">Success</span>' if success else '<span style="color:#d62728">Failed</span>'
    text = sentence.rstrip(".")
    return f"**{verdict}: {md_text(text)}.** · {md_text(mode)} mode · `{(key or '?').replace('`', '')}`"


class SimPanel:
    """Run in sim and replay, for one client."""

    def __init__(self, client: viser.ClientHandle, dispatch: Dispatch) -> None:
        self.client = client
        self.player = ReplayPlayer(client)
        gui = client.gui
        with gui.add_folder("Simulation"):
            gui_mode = gui.add_dropdown("Mode", SIM_MODES, initial_value=SIM_MODES[0])
            gui_store = gui.add_checkbox("Store as sim label", initial_value=False)
            gui_run = gui.add_button("Run in sim", hint="Space: run the selected candidate in pybullet")
            gui_progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            gui_banner = gui.add_markdown("")
            gui_play = gui.add_button("Play / pause", disabled=True)
            gui_frame = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0, disabled=True)
            gui_speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
            gui_clear = gui.add_button("Clear replay", disabled=True)
        self.gui = SimGui(gui_mode, gui_store, gui_run, gui_progress, gui_banner, gui_play, gui_frame, gui_speed, gui_clear)
        on_value(gui_mode, dispatch, lambda v: intents.SetSimMode(v))
        on_value(gui_store, dispatch, lambda v: intents.SetStoreSim(v))
        on_press(gui_run, dispatch, lambda: intents.RunSim())
        self.command = gui.add_command("Run in sim", hotkey="space")
        on_press(self.command, dispatch, lambda: intents.RunSim(play=True))
        on_press(gui_play, dispatch, lambda: intents.PlayPause())
        on_value(gui_frame, dispatch, lambda v: intents.ScrubReplay(v))
        on_value(gui_speed, dispatch, lambda v: intents.SetSpeed(v))
        on_press(gui_clear, dispatch, lambda: intents.ClearReplay())
        self.player.on_frame.append(self._on_frame)

    @property
    def replaying(self) -> bool:
        """Whether a replay is loaded (playing or not)."""
        return self.player.trace is not None

    def _on_frame(self, frame: int) -> None:
        show(self.gui.gui_frame, frame)

    def render(self, state: ClientState) -> None:
        show(self.gui.gui_mode, state.sim_mode)
        show(self.gui.gui_store, state.store_sim)
        show(self.gui.gui_speed, state.speed)
        self.player.speed = float(state.speed.rstrip("x"))

    def running(self, key: str | None, mode: str | None) -> None:
        """Show that a run is in progress (None: it ended)."""
        if key is None:
            self.gui.gui_progress.visible = False
            self.gui.gui_run.disabled = False
            return
        self.gui.gui_run.disabled = True
        self.gui.gui_progress.visible = True
        self.gui.gui_progress.value = 50.0
        self.gui.gui_banner.content = f"simulating `{key}` ({md_text(mode)} mode) …"

    def banner(self, text: str) -> None:
        self.gui.gui_banner.content = text

    def show_outcome(self, outcome: GraspOutcome, key: str | None, mode: str, play: bool = False) -> bool:
        """Show an outcome's banner and load its replay (if it has a trace), at its first frame.

        The replay waits for Play unless ``play`` (started from Space): then it plays once and
        holds its last frame. Returns whether a replay was loaded.
        """
        self.banner(outcome_banner(bool(outcome.success), outcome.sentence(), key, mode))
        if outcome.trace is None:
            return False
        self.player.load(outcome.trace)
        self.gui.gui_frame.max = max(1, self.player.n_frames - 1)
        self._controls_enabled(True)
        if play:
            self.player.play()
        return True

    def play_pause(self) -> None:
        if self.player.playing:
            self.player.pause()
        else:
            self.player.play()

    def scrub(self, frame: int) -> None:
        if not self.player.playing and frame != self.player.frame:
            self.player.show_frame(frame)

    def clear(self) -> None:
        self.player.clear()
        self._controls_enabled(False)
        self.banner("")

    def _controls_enabled(self, enabled: bool) -> None:
        for handle in (self.gui.gui_play, self.gui.gui_frame, self.gui.gui_clear):
            handle.disabled = not enabled

    def close(self) -> None:
        self.player.stop()  # no frame is drawn after the session (and perhaps the server) has gone
