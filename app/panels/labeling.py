"""The Labeling, Training and Sharing panels (seed 001 §3.6): 0/1/2 with hotkeys, undo/redo,
progress, pre-labeling, the sign-in dialog, the token, training and presenter mode."""

from __future__ import annotations

import html
import json
from dataclasses import dataclass

import viser

from app import intents
from app.markup import md_text
from app.records import TRAIN_SAVE_BEST, TRAIN_SAVE_OPTIONS, TrainReport
from app.state import ADVANCE_MODES, ClientState
from app.widgets import Dispatch, on_press, on_value, show

LABEL_BUTTONS = ((0, "0 Bad"), (1, "1 Mediocre"), (2, "2 Perfect"))
LABELER_STORAGE_KEY = "grasplab.labeler"  # localStorage key: the name is remembered per browser
HOTKEYS = (  # (command label, key, modifier, intent)
    ("Label 0 (bad)", "0", None, lambda: intents.Label(0)),
    ("Label 1 (mediocre)", "1", None, lambda: intents.Label(1)),
    ("Label 2 (perfect)", "2", None, lambda: intents.Label(2)),
    ("Clear label", "backspace", None, lambda: intents.ClearLabel()),
    ("Undo", "Z", "cmd/ctrl", lambda: intents.Undo()),
    ("Redo", "Z", "cmd/ctrl+shift", lambda: intents.Redo()),
    ("Next candidate", "N", None, lambda: intents.Step(+1)),
    ("Previous candidate", "P", None, lambda: intents.Step(-1)),
    ("Next unlabeled", "U", None, lambda: intents.NextUnlabeled()),
)


@dataclass
class LabelingGui:
    """Handles of the labeling, training and sharing panels."""

    gui_labeler: viser.GuiTextHandle
    gui_switch: viser.GuiButtonHandle
    gui_token: viser.GuiTextHandle | None
    gui_mode: viser.GuiMarkdownHandle
    gui_buttons: dict[str, viser.GuiButtonHandle]
    gui_advance: viser.GuiDropdownHandle
    gui_progress: viser.GuiProgressBarHandle
    gui_counts: viser.GuiMarkdownHandle
    gui_prelabel: viser.GuiButtonHandle
    gui_train: viser.GuiButtonHandle
    gui_train_progress: viser.GuiProgressBarHandle
    gui_train_table: viser.GuiMarkdownHandle
    gui_present: viser.GuiCheckboxHandle
    gui_follow: viser.GuiCheckboxHandle
    gui_sharing: viser.GuiMarkdownHandle


def remember_labeler_html(name: str) -> str:
    """A hidden element whose onerror stores the labeler's name in this browser.

    viser keeps no per-browser state, so this one line of script is the only custom
    front-end code of the app.
    """
    value = html.escape(json.dumps(name), quote=True)
    key = html.escape(json.dumps(LABELER_STORAGE_KEY), quote=True)
    return f'<img src="data:," alt="" style="display:none" onerror="localStorage.setItem({key}, {value})">'


def restore_labeler_html() -> str:
    """A hidden element whose onerror types the remembered name into the sign-in box and
    presses "Start labeling" (the sign-in modal's input is labelled "Your name")."""
    key = json.dumps(LABELER_STORAGE_KEY)
    script = (
        f"const n = localStorage.getItem({key}); if (!n) return;"
        "const l = [...document.querySelectorAll('label')].find(e => e.textContent === 'Your name');"
        "const i = l && l.parentElement.parentElement.nextElementSibling.querySelector('input');"
        "if (!i) return;"
        "Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(i, n);"
        "i.dispatchEvent(new Event('input', {bubbles: true}));"
        "setTimeout(() => { const b = [...document.querySelectorAll('button')]"
        ".find(e => e.textContent === 'Start labeling'); if (b) b.click(); }, 400);"
    )
    handler = html.escape(f"setTimeout(() => {{ {script} }}, 300)", quote=True)
    return f'<img src="data:," alt="" style="display:none" onerror="{handler}">'


def train_markdown(report: TrainReport) -> str:
    """The Train button's table: the same note, rows and choice as `grasplab train` prints."""
    kind = "leave-one-scene-out" if report.cross_validated else "on the training labels (fewer than 3 scenes)"
    if report.picked:
        why = "your pick" + ("" if report.best is None else f"; the best held-out is {md_text(report.best)}")
    elif report.best is not None:
        why = "the best held-out"
    else:
        why = "the default: no held-out figures to choose by"
    lines = [
        f"**{report.n_candidates:,} labeled candidates in {report.n_scenes} scenes**, NDCG@10 {kind}; "
        f"saved **{md_text(report.selected)}** ({why}) as `{md_text(report.model_name)}`",
    ]
    if report.note:
        lines += ["", md_text(report.note)]
    lines += ["", "| ranker | NDCG@10 | ± | top-1 | fit s | saved |", "|---|---|---|---|---|---|"]
    for row in report.rows:
        mark = "★" if row.ranker == report.selected else ""
        lines.append(
            f"| {md_text(row.ranker)} | {row.ndcg_mean:.3f} | {row.ndcg_std:.3f} | {row.top1_precision:.2f} "
            f"| {row.fit_seconds:.2f} | {mark} |"
        )
    return "\n".join(lines)


class LabelingPanel:
    """Labeling, training and sharing widgets of one client, and its labeling hotkeys."""

    def __init__(self, client: viser.ClientHandle, dispatch: Dispatch, token_box: bool) -> None:
        self.client = client
        self.dispatch = dispatch
        self._memory_html: viser.GuiHtmlHandle | None = None
        self._modal: viser.GuiModalHandle | None = None
        self.commands: list[viser.CommandHandle] = []
        gui = client.gui
        with gui.add_folder("Labeling", order=-10):
            gui_labeler = gui.add_text("Labeler", initial_value="", disabled=True)
            gui_switch = gui.add_button("Switch labeler")
            gui_token = None
            if token_box:
                with gui.add_form("Unlock") as form:
                    gui_token = gui.add_text("Token", initial_value="", hint="Enter the labeling token, then Enter")
                    gui_unlock = gui.add_button("Unlock")
                token = gui_token

                @form.on_submit
                async def _(event: viser.GuiEvent) -> None:
                    if event.client is not None:
                        dispatch(intents.SubmitToken(token.value))

                on_press(gui_unlock, dispatch, lambda: intents.SubmitToken(token.value))
            gui_mode = gui.add_markdown("")
            buttons: dict[str, viser.GuiButtonHandle] = {}
            for value, name in LABEL_BUTTONS:
                buttons[str(value)] = gui.add_button(name, color=("red", "yellow", "green")[value])
            for name in ("Clear", "Undo", "Redo"):
                buttons[name] = gui.add_button(name)
            gui_advance = gui.add_dropdown("After a label", ADVANCE_MODES, initial_value=ADVANCE_MODES[0])
            gui_progress = gui.add_progress_bar(0.0, color="green")
            gui_counts = gui.add_markdown("")
            gui_prelabel = gui.add_button("Mark prefiltered as bad", hint="auto 0 labels for the prefilter's rejects")
        with gui.add_folder("Training", expand_by_default=False):
            gui_train_save = gui.add_dropdown(
                "Save", TRAIN_SAVE_OPTIONS, initial_value=TRAIN_SAVE_BEST,
                hint="Which ranker Train saves: the best held-out (leave-one-scene-out) or one you pick",
            )
            gui_train = gui.add_button("Train", hint="Train the rankers on every label in the store")
            gui_train_progress = gui.add_progress_bar(0.0, visible=False)
            gui_train_table = gui.add_markdown("")
        with gui.add_folder("Sharing", expand_by_default=False):
            gui_present = gui.add_checkbox("Present to others", initial_value=False)
            gui_follow = gui.add_checkbox("Follow presenter", initial_value=True)
            gui_sharing = gui.add_markdown("Nobody is presenting.")
        self.gui = LabelingGui(
            gui_labeler, gui_switch, gui_token, gui_mode, buttons, gui_advance, gui_progress, gui_counts, gui_prelabel,
            gui_train, gui_train_progress, gui_train_table, gui_present, gui_follow, gui_sharing,
        )
        on_press(gui_switch, dispatch, lambda: intents.AskLabeler())
        for value, _name in LABEL_BUTTONS:
            on_press(buttons[str(value)], dispatch, lambda v=value: intents.Label(v))
        on_press(buttons["Clear"], dispatch, lambda: intents.ClearLabel())
        on_press(buttons["Undo"], dispatch, lambda: intents.Undo())
        on_press(buttons["Redo"], dispatch, lambda: intents.Redo())
        on_press(gui_prelabel, dispatch, lambda: intents.Prelabel())
        on_press(gui_train, dispatch, lambda: intents.Train(gui_train_save.value))
        on_value(gui_advance, dispatch, lambda v: intents.SetAdvance(v))
        on_value(gui_present, dispatch, lambda v: intents.SetPresent(v))
        on_value(gui_follow, dispatch, lambda v: intents.SetFollow(v))

    def bind_hotkeys(self) -> None:
        """Register the labeling hotkeys (viser's command API)."""
        for label, key, modifier, make in HOTKEYS:
            command = self.client.gui.add_command(label, hotkey=key, modifier=modifier)  # type: ignore[arg-type]
            on_press(command, self.dispatch, make)
            self.commands.append(command)

    # ------------------------------------------------------------------ sign-in

    def ask_labeler(self, name: str | None, asks_token: bool) -> None:
        """The sign-in modal: asked on connect; a remembered name fills it by itself.

        When the server has a labeling token the modal asks for it too (leave it empty to
        sign in read-only and enter it later in the Labeling panel).
        """
        self.close_modal()
        gui = self.client.gui
        dispatch = self.dispatch
        with gui.add_modal("Who is labeling?") as modal:
            text = "Labels, undo history and where you left off are kept per labeler."
            if asks_token:
                text += (
                    " This server needs a **labeling token** to label: enter the one you were given. "
                    "Without it you can look, but not label."
                )
            gui.add_markdown(text)
            gui_name = gui.add_text("Your name", initial_value=name or "")
            gui_token = gui.add_text("Labeling token", initial_value="") if asks_token else None
            gui_start = gui.add_button("Start labeling")
            gui_view = gui.add_button("View only", color="gray")
            gui.add_html(restore_labeler_html())
        self._modal = modal
        on_press(
            gui_start, dispatch,
            lambda: intents.SignIn(gui_name.value, gui_token.value if gui_token is not None else None),
        )

        @gui_view.on_click
        async def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self.close_modal()

    def close_modal(self) -> None:
        if self._modal is not None:
            self._modal.close()
            self._modal = None

    def remember(self, name: str) -> None:
        """Remember the labeler's name in this browser."""
        if self._memory_html is not None:
            self._memory_html.remove()
        self._memory_html = self.client.gui.add_html(remember_labeler_html(name))

    # ------------------------------------------------------------------ rendering

    def render(self, state: ClientState, can_label: bool, can_train: bool) -> None:
        """Labeler, mode line, buttons' enabled state and the choices."""
        show(self.gui.gui_labeler, state.labeler or "")
        for button in (*self.gui.gui_buttons.values(), self.gui.gui_prelabel):
            button.disabled = not can_label
        self.gui.gui_train.disabled = not can_train
        if not state.unlocked:
            text = "**read-only**: enter the token to label"
        elif state.labeler is None:
            text = "Enter your name above to label"
        else:
            text = f"labeling as **{md_text(state.labeler)}**"
        self.gui.gui_mode.content = text
        show(self.gui.gui_advance, state.advance)
        show(self.gui.gui_follow, state.follow)

    def render_progress(self, percent: float, counts: str) -> None:
        self.gui.gui_progress.value = percent
        self.gui.gui_counts.content = counts

    def render_sharing(self, presenting: bool, presenter_exists: bool, follow: bool) -> None:
        show(self.gui.gui_present, presenting)
        if presenting:
            text = "You are presenting: followers see your scene, selection and replays."
        elif presenter_exists and follow:
            text = "Following the presenter."
        elif presenter_exists:
            text = "Someone is presenting (not following)."
        else:
            text = "Nobody is presenting."
        self.gui.gui_sharing.content = text

    def train_progress(self, percent: float | None) -> None:
        bar = self.gui.gui_train_progress
        if percent is None:
            bar.visible = False
        else:
            bar.visible = True
            bar.value = float(min(100.0, max(0.0, percent)))

    def show_report(self, report: TrainReport) -> None:
        self.gui.gui_train_table.content = train_markdown(report)

    def close(self) -> None:
        self.commands.clear()
