"""The inspector panel of the selected candidate: summary, the features with chips, plots.

It renders an ``Explanation`` record (the same content `grasplab plan --explain KEY`
prints as text), so the browser and the CLI agree.
"""

from __future__ import annotations

import html

import numpy as np
import viser

from app.colormap import RATING_COLORS
from app.inspector_text import summary_rows
from app.records import Explanation, FeatureRow
from core.grasps import GraspSet

EMPTY = "*Click a candidate, or press Next.*"


def chip(rating: str | None) -> str:
    if not rating or rating not in RATING_COLORS:
        return ""
    r, g, b = RATING_COLORS[rating]
    return (
        f'<span title="{rating}" style="display:inline-block;width:0.8em;height:0.8em;'
        f'border-radius:50%;background:rgb({r},{g},{b})"></span>'
    )


def features_table_html(rows: tuple[FeatureRow, ...]) -> str:
    """An HTML table of all features, grouped, with units and red/yellow/green chips."""
    parts = ['<table style="width:100%;font-size:0.75em;border-collapse:collapse">']
    group = None
    for row in rows:
        if row.group != group:
            group = row.group
            parts.append(f'<tr><th colspan="3" style="text-align:left;padding-top:0.5em">{html.escape(group)}</th></tr>')
        text = "nan" if not np.isfinite(row.value) else f"{row.value:.4g}"
        parts.append(
            f'<tr title="{html.escape(row.meaning)}"><td>{html.escape(row.name)}</td>'
            f'<td style="text-align:right">{text} {html.escape(row.unit)}</td><td>{chip(row.rating)}</td></tr>'
        )
    parts.append("</table>")
    return "".join(parts)


class InspectorPanel:
    """The GUI folder that shows one selected candidate."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        gui = client.gui
        with gui.add_folder("Inspector"):
            self.gui_summary = gui.add_markdown(EMPTY)
            self.gui_pair_image = gui.add_image(np.zeros((24, 32, 3), np.uint8), label="Contact pair", visible=False)
            self.gui_plots: list[viser.GuiPlotlyHandle] = []
            self.gui_features = gui.add_html("")
        self._plot_folder = gui.add_folder("Feature plots", expand_by_default=True)

    def clear(self) -> None:
        self.gui_summary.content = EMPTY
        self.gui_features.content = ""
        self.gui_pair_image.visible = False
        for plot in self.gui_plots:
            plot.visible = False

    def show(
        self, grasps: GraspSet, index: int, label: int, source: str | None, explanation: Explanation,
        by_source: dict[str, tuple[int, str]] | None = None,
    ) -> None:
        """Fill the panel for candidate ``index`` from its explanation."""
        from app.plots import explanation_figures, pair_image

        rows = summary_rows(grasps, index, label, source, explanation.table_z, by_source)
        self.gui_summary.content = "\n".join(
            f"- **{name}**: `{value}`" if name == "key" else f"- **{name}**: {html.escape(value)}" for name, value in rows
        )
        self.gui_features.content = features_table_html(explanation.features)
        image = pair_image(explanation)
        if image is not None:
            self.gui_pair_image.image = image
            self.gui_pair_image.visible = True
        figures = explanation_figures(explanation)
        with self._plot_folder:
            while len(self.gui_plots) < len(figures):
                self.gui_plots.append(self.client.gui.add_plotly(figures[len(self.gui_plots)], aspect=1.6))
        for plot, figure in zip(self.gui_plots, figures):
            plot.figure = figure
            plot.visible = True
        for plot in self.gui_plots[len(figures):]:
            plot.visible = False
