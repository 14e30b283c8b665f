"""The Planner, Colour, Filters and Selection panels of the inspection view."""

from __future__ import annotations

from dataclasses import dataclass

import viser

from app import intents, validate
from app.colormap import UNLABELED, legend_gradient
from app.config import PlannerBounds
from app.markup import md_text
from app.planner_choice import PLANNER_OPTIONS, uses_edge_pairs
from app.state import (
    DENSITY_OPTIONS,
    MAX_TOP_N,
    NO_RANGE,
    ORDER_MODES,
    RANGE_STEPS,
    ClientState,
    color_options,
    drawn_line,
    range_options,
)
from app.view_model import LABEL_FILTERS, Legend, count_line, plan_note
from app.widgets import Dispatch, on_press, on_submit, on_value, show, show_options


@dataclass
class InspectionGui:
    """Handles of the planner, colour, filter and selection panels."""

    gui_sample: viser.GuiTextHandle
    gui_seed: viser.GuiTextHandle
    gui_ranker: viser.GuiDropdownHandle
    gui_replan: viser.GuiButtonHandle
    gui_progress: viser.GuiProgressBarHandle
    gui_color_by: viser.GuiDropdownHandle
    gui_legend_image: viser.GuiImageHandle
    gui_legend_text: viser.GuiMarkdownHandle
    gui_top_n: viser.GuiTextHandle
    gui_range_feature: viser.GuiDropdownHandle
    gui_range: viser.GuiMultiSliderHandle
    gui_range_lo: viser.GuiTextHandle
    gui_range_hi: viser.GuiTextHandle
    gui_density: viser.GuiDropdownHandle
    gui_labels: viser.GuiDropdownHandle
    gui_hide_prefiltered: viser.GuiCheckboxHandle
    gui_count: viser.GuiMarkdownHandle
    gui_order: viser.GuiDropdownHandle
    gui_prev: viser.GuiButtonHandle
    gui_next: viser.GuiButtonHandle
    gui_key: viser.GuiTextHandle
    gui_jump: viser.GuiButtonHandle
    gui_frame_selection: viser.GuiButtonHandle
    gui_planner: viser.GuiDropdownHandle
    gui_picking_order: viser.GuiMarkdownHandle
    gui_plan_note: viser.GuiMarkdownHandle


def typed_settings(sample_size: object, seed: object) -> tuple[int, int] | None:
    """The (sample size, seed) typed in the Planner boxes, read as the server reads them; None
    when either is not a whole number."""
    try:
        return (
            int(validate.typed_number(sample_size, -float("inf"), float("inf"), "Sample size")),
            int(validate.typed_number(seed, -float("inf"), float("inf"), "Seed")),
        )
    except validate.Rejected:
        return None


def number_text(value: float) -> str:
    """A number as a box shows it: whole numbers without a point, others to 4 significant digits."""
    return f"{int(value)}" if float(value).is_integer() else f"{value:.4g}"


def range_texts(lo: float, hi: float) -> tuple[str, str]:
    """What the Range min and max boxes show for the thumbs at ``lo`` and ``hi``. Rounded, they may
    lie just outside the feature's bounds: a box sent back as shown means the thumb's exact value."""
    return number_text(lo), number_text(hi)


class InspectionPanel:
    """Planner settings, colour-by with its legend, filters with the count, and selection."""

    def __init__(
        self, client: viser.ClientHandle, dispatch: Dispatch, state: ClientState, bounds: PlannerBounds,
        rankers: list[str],
    ) -> None:
        gui = client.gui
        with gui.add_folder("Planner"):
            gui_planner = gui.add_dropdown(
                "Planner", PLANNER_OPTIONS, initial_value=state.planner,
                hint="edge_pairs (seed 001), gpa: the decision flow, or one GPA mode on every object (seed 000)",
            )
            with gui.add_form(None) as planner_form:
                gui_sample = gui.add_text(
                    "Sample size", initial_value=str(state.sample_size),
                    hint=f"Pairs sampled, {bounds.min_sample_size:,}..{bounds.max_sample_size:,}; Enter or Re-plan applies it",
                )
                gui_seed = gui.add_text(
                    "Seed", initial_value=str(state.seed), hint=f"0..{bounds.max_seed:,}; Enter or Re-plan applies it"
                )
            gui_ranker = gui.add_dropdown("Ranker", rankers, initial_value=state.ranker)
            gui_replan = gui.add_button("Re-plan", hint="Run the planner again with this sample size and seed")
            gui_progress = gui.add_progress_bar(0.0, visible=False)
            gui_plan_note = gui.add_markdown("")
            gui_picking_order = gui.add_markdown("")
        with gui.add_folder("Colour"):
            gui_color_by = gui.add_dropdown("Colour by", ("score",), initial_value="score")
            gui_legend_image = gui.add_image(legend_gradient(), label=None)
            gui_legend_text = gui.add_markdown("")
        with gui.add_folder("Filters"):
            with gui.add_form(None) as top_form:
                gui_top_n = gui.add_text(
                    "Top N (0 = all)", initial_value="0", hint=f"Keep the N best by score, 0..{MAX_TOP_N}"
                )
            gui_range_feature = gui.add_dropdown("Range on", (NO_RANGE,), initial_value=NO_RANGE)
            gui_range = gui.add_multi_slider(
                "Range", min=0.0, max=1.0, step=1.0 / RANGE_STEPS, initial_value=(0.0, 1.0), disabled=True
            )
            with gui.add_form(None) as range_form:
                gui_range_lo = gui.add_text("Range min", initial_value="", disabled=True, hint="Type a value, then Enter")
                gui_range_hi = gui.add_text("Range max", initial_value="", disabled=True, hint="Type a value, then Enter")
            gui_labels = gui.add_dropdown("Show", LABEL_FILTERS, initial_value="all")
            gui_hide_prefiltered = gui.add_checkbox("Hide prefiltered", initial_value=False)
            gui_density = gui.add_dropdown(
                "Glyphs drawn", DENSITY_OPTIONS, initial_value=state.density,
                hint="How many of the shown candidates are drawn: the best by score, and every labeled one",
            )
            gui_count = gui.add_markdown("")
        with gui.add_folder("Selection"):
            gui_order = gui.add_dropdown("Order", ORDER_MODES, initial_value=state.order)
            gui_prev = gui.add_button("Previous")
            gui_next = gui.add_button("Next")
            gui_key = gui.add_text("Key", initial_value="")
            gui_jump = gui.add_button("Jump to key")
            gui_frame_selection = gui.add_button("Frame selection", hint="Move the camera to the selected candidate")
        self.gui = InspectionGui(
            gui_sample, gui_seed, gui_ranker, gui_replan, gui_progress, gui_color_by, gui_legend_image,
            gui_legend_text, gui_top_n, gui_range_feature, gui_range, gui_range_lo, gui_range_hi, gui_density,
            gui_labels, gui_hide_prefiltered, gui_count, gui_order, gui_prev, gui_next, gui_key, gui_jump,
            gui_frame_selection, gui_planner, gui_picking_order, gui_plan_note,
        )
        self._server_settings = (state.sample_size, state.seed)  # the session starts at the server's
        self._asked: tuple[int, int] | None = None  # what this page last asked for with Re-plan

        def replan() -> intents.Intent:
            self._asked = typed_settings(gui_sample.value, gui_seed.value)
            return intents.Replan(gui_sample.value, gui_seed.value)

        on_submit(planner_form, dispatch, replan)
        on_press(gui_replan, dispatch, replan)
        on_value(gui_sample, dispatch, lambda v: intents.TypePlanner(v, gui_seed.value))
        on_value(gui_seed, dispatch, lambda v: intents.TypePlanner(gui_sample.value, v))
        on_value(gui_ranker, dispatch, lambda v: intents.SetRanker(v))
        on_value(gui_planner, dispatch, lambda v: intents.SetPlanner(v))
        on_value(gui_color_by, dispatch, lambda v: intents.SetColorBy(v))
        on_value(gui_top_n, dispatch, lambda v: intents.SetTopN(v))
        on_submit(top_form, dispatch, lambda: intents.SetTopN(gui_top_n.value, submitted=True))
        on_value(gui_range_feature, dispatch, lambda v: intents.SetRangeFeature(v))
        on_value(gui_range, dispatch, lambda v: intents.SetRange(v))
        on_submit(range_form, dispatch, lambda: intents.SetRangeTyped(gui_range_lo.value, gui_range_hi.value))
        on_value(gui_range_lo, dispatch, lambda v: intents.TypeRange(v, gui_range_hi.value))
        on_value(gui_range_hi, dispatch, lambda v: intents.TypeRange(gui_range_lo.value, v))
        on_value(gui_labels, dispatch, lambda v: intents.SetLabelFilter(v))
        on_value(gui_hide_prefiltered, dispatch, lambda v: intents.SetHidePrefiltered(v))
        on_value(gui_density, dispatch, lambda v: intents.SetDensity(v))
        on_value(gui_order, dispatch, lambda v: intents.SetOrder(v))
        on_press(gui_prev, dispatch, lambda: intents.Step(-1))
        on_press(gui_next, dispatch, lambda: intents.Step(+1))
        on_press(gui_jump, dispatch, lambda: intents.JumpToKey(gui_key.value))
        on_press(gui_frame_selection, dispatch, lambda: intents.FrameSelection())

    # ------------------------------------------------------------------ rendering

    def render_planner(self, state: ClientState, rankers: list[str], typed: tuple[int, int] | None = None) -> None:
        """The planner controls; the boxes keep what is typed and not yet applied (``typed``: what it reads as)."""
        sample_text, seed_text = state.typed_planner or (str(state.sample_size), str(state.seed))
        show(self.gui.gui_sample, sample_text)
        show(self.gui.gui_seed, seed_text)
        show_options(self.gui.gui_ranker, rankers, state.ranker)
        show(self.gui.gui_planner, state.planner)
        self.gui.gui_picking_order.content = state.picking_order
        self.render_plan_note(state, typed)

    def render_plan_note(self, state: ClientState, typed: tuple[int, int] | None = None) -> None:
        """The line under Re-plan: why the plan is at its settings, and what is typed (if it differs)."""
        labeler = None if state.labeler is None else md_text(state.labeler)
        note = plan_note(state.sample_size, state.seed, self._server_settings, self._asked, labeler, typed=typed)
        self.gui.gui_plan_note.content = note if uses_edge_pairs(state.planner) else ""  # others have no sample

    def render_options(self, state: ClientState, range_bounds: tuple[float, float]) -> None:
        """Colour-by and range options of the shown candidates, and the range slider's extent."""
        show_options(self.gui.gui_color_by, color_options(state), state.color_by)
        feature = state.filters.range_feature
        show_options(self.gui.gui_range_feature, range_options(state), feature or NO_RANGE)
        slider = self.gui.gui_range
        boxes = (self.gui.gui_range_lo, self.gui.gui_range_hi)
        if feature is None:
            slider.disabled = True
            for box in boxes:
                box.disabled = True
                show(box, "")
            return
        for box in boxes:
            box.disabled = False
        lo, hi = range_bounds
        if (slider.min, slider.max) != (lo, hi):
            slider.min, slider.max = lo, hi
            slider.step = (hi - lo) / RANGE_STEPS
        slider.disabled = False

    def render_filters(self, state: ClientState) -> None:
        filters = state.filters
        show(self.gui.gui_top_n, str(min(filters.top_n, MAX_TOP_N)))
        show(self.gui.gui_density, state.density)
        show(self.gui.gui_labels, filters.labels)
        show(self.gui.gui_hide_prefiltered, filters.hide_prefiltered)
        show(self.gui.gui_order, state.order)
        if filters.range_feature is not None:
            slider = self.gui.gui_range
            lo = max(slider.min, filters.range_lo)
            hi = min(slider.max, filters.range_hi)
            show(self.gui.gui_range, (float(lo), float(hi)))
            lo_text, hi_text = state.typed_range or range_texts(lo, hi)  # typed: kept until Enter
            show(self.gui.gui_range_lo, lo_text)
            show(self.gui.gui_range_hi, hi_text)

    def render_count(self, state: ClientState, drawn: int | None = None) -> None:
        grasps = state.grasps
        total = 0 if grasps is None else len(grasps)
        shown = int(state.mask.sum())
        labeled = int((state.labels != UNLABELED).sum())
        text = f"{count_line(shown, total)} · {labeled:,} labeled"
        if drawn is not None:
            text += f"  \n{drawn_line(state, drawn)}"
        self.gui.gui_count.content = text

    def render_legend(self, legend: Legend) -> None:
        if legend.kind == "continuous":
            unit = f" {md_text(legend.unit)}" if legend.unit else ""
            self.gui.gui_legend_image.visible = True
            self.gui.gui_legend_text.content = (
                f"**{md_text(legend.title)}** · min {legend.lo:.4g}{unit} · max {legend.hi:.4g}{unit}"
            )
        else:
            self.gui.gui_legend_image.visible = False
            chips = " ".join(f'<span style="color:rgb{color}">■</span> {name}' for name, color in legend.categories)
            self.gui.gui_legend_text.content = f"**{md_text(legend.title)}** · {chips}"

    def render_key(self, key: str | None) -> None:
        show(self.gui.gui_key, key or "")

    def progress(self, percent: float | None) -> None:
        """Show the planner's progress (None hides it)."""
        bar = self.gui.gui_progress
        if percent is None:
            bar.visible = False
            self.gui.gui_replan.disabled = False
        else:
            bar.visible = True
            bar.value = float(min(100.0, max(0.0, percent)))
            self.gui.gui_replan.disabled = True
