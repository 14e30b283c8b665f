"""The inspector panel of the selected candidate: summary, why it scores what it scores,
the features grouped (collapsible, with their bands and meaning in the row), and plots.

It renders an ``Explanation`` and a ``ScoreBreakdown`` (the same content `grasplab plan
--explain KEY` prints as text), so the browser and the CLI agree. The plots are sent in a
second step (``show_plots``), after the rest of the panel, so a fast labeler never waits
for the plots of a candidate already left behind.
"""

from __future__ import annotations

import html

import numpy as np
import viser

from app.colormap import GREEN, RATING_COLORS, RED
from app.contributions import TOP_K, ScoreBreakdown
from app.inspector_text import band_text, summary_rows
from app.records import Explanation, FeatureRow
from core.grasps import GraspSet

EMPTY = "*Click a candidate, or press Next.*"
BAR_WIDTH_PX = 110  # the longest contribution bar
NOT_RATED = "no band"


def chip(rating: str | None) -> str:
    """A coloured dot and the rating's word (the word is there without hovering)."""
    if not rating or rating not in RATING_COLORS:
        return f'<span style="color:#888">{NOT_RATED}</span>'
    r, g, b = RATING_COLORS[rating]
    return (
        f'<span style="display:inline-block;width:0.7em;height:0.7em;border-radius:50%;'
        f'background:rgb({r},{g},{b})"></span> {rating}'
    )


def _value_text(row: FeatureRow) -> str:
    return "nan" if not np.isfinite(row.value) else f"{row.value:.4g} {row.unit}".strip()


def features_html(rows: tuple[FeatureRow, ...]) -> str:
    """Every feature, one collapsible group each (closed), with value, rating, bands and meaning.

    A group's summary line counts its red and yellow ratings, so a closed panel still says
    where to look.
    """
    groups: dict[str, list[FeatureRow]] = {}
    for row in rows:
        groups.setdefault(row.group, []).append(row)
    parts = ['<div style="font-size:0.75em">']
    for group, members in groups.items():
        red = sum(r.rating == "red" for r in members)
        yellow = sum(r.rating == "yellow" for r in members)
        flags = ", ".join(f"{n} {word}" for n, word in ((red, "red"), (yellow, "yellow")) if n) or "all green or unrated"
        parts.append(
            f'<details><summary><b>{html.escape(group)}</b> · {len(members)} features · {flags}</summary>'
            '<table style="width:100%;border-collapse:collapse">'
        )
        for row in members:
            # name, value and rating on one line; meaning and bands below across the panel's
            # width (bands kept in the value's narrow column wrapped the meaning line by line)
            bands = band_text(row)
            below = html.escape(row.meaning) + (f" · {html.escape(bands)}" if bands else "")
            parts.append(
                '<tr style="border-top:1px solid #ddd">'
                f'<td style="padding:2px 0 0 0"><code>{html.escape(row.name)}</code></td>'
                f'<td style="text-align:right;white-space:nowrap">{html.escape(_value_text(row))} {chip(row.rating)}</td>'
                f'</tr><tr><td colspan="2" style="color:#666;padding:0 0 2px 0">{below}</td></tr>'
            )
        parts.append("</table></details>")
    parts.append("</div>")
    return "".join(parts)


def breakdown_html(breakdown: ScoreBreakdown | None, k: int = TOP_K) -> str:
    """The score's largest contributions up and down, as a bar chart in HTML."""
    if breakdown is None:
        return '<div style="font-size:0.75em;color:#666">This ranker gives no per-feature contributions.</div>'
    if breakdown.kind == "heuristic":
        rows = sorted(breakdown.terms, key=lambda t: t.contribution)
        title = "Heuristic score = −Σ weight × penalty; its terms:"
    else:
        ups, downs = breakdown.top(k)
        rows = [*ups, *downs]
        title = f"Largest contributions (weight × standardised value), {k} up and {k} down:"
    largest = max((abs(t.contribution) for t in rows), default=0.0) or 1.0
    parts = [
        f'<div style="font-size:0.75em"><b>score {breakdown.score:.4g}</b> · {html.escape(breakdown.ranker)}<br>'
        f'{html.escape(title)}<table style="width:100%;border-collapse:collapse">'
    ]
    for term in rows:
        width = round(BAR_WIDTH_PX * abs(term.contribution) / largest)
        r, g, b = GREEN if term.contribution > 0 else RED
        parts.append(
            f'<tr><td style="white-space:nowrap">{html.escape(term.name)}</td>'
            f'<td style="width:{BAR_WIDTH_PX}px"><div style="height:0.7em;width:{width}px;'
            f'background:rgb({r},{g},{b})"></div></td>'
            f'<td style="text-align:right">{term.contribution:+.3f}</td></tr>'
        )
    if not rows:
        parts.append("<tr><td>every term is 0</td></tr>")
    parts.append("</table></div>")
    return "".join(parts)


class InspectorPanel:
    """The GUI folder that shows one selected candidate."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        gui = client.gui
        with gui.add_folder("Inspector"):
            self.gui_summary = gui.add_markdown(EMPTY)
            self.gui_breakdown = gui.add_html("")
            self.gui_pair_image = gui.add_image(np.zeros((24, 32, 3), np.uint8), label="Contact pair", visible=False)
            self.gui_features = gui.add_html("")
        self.gui_plots: list[viser.GuiPlotlyHandle] = []
        self._plot_folder = gui.add_folder("Feature plots", expand_by_default=False)
        self.plotted_key: str | None = None

    def clear(self) -> None:
        self.gui_summary.content = EMPTY
        self.gui_breakdown.content = ""
        self.gui_features.content = ""
        self.gui_pair_image.visible = False
        self.plotted_key = None
        for plot in self.gui_plots:
            plot.visible = False

    def show(
        self, grasps: GraspSet, index: int, label: int, source: str | None, explanation: Explanation,
        by_source: dict[str, tuple[int, str]] | None = None, breakdown: ScoreBreakdown | None = None,
        pair_image: np.ndarray | None = None,
    ) -> None:
        """Fill the panel (all but the plots) for candidate ``index``."""
        rows = summary_rows(grasps, index, label, source, explanation.table_z, by_source)
        self.gui_summary.content = "\n".join(
            f"- **{name}**: `{value}`" if name == "key" else f"- **{name}**: {html.escape(value)}" for name, value in rows
        )
        self.gui_breakdown.content = breakdown_html(breakdown)
        self.gui_features.content = features_html(explanation.features)
        if pair_image is not None:
            self.gui_pair_image.image = pair_image
            self.gui_pair_image.visible = True

    def show_plots(self, key: str, figures: list) -> None:
        """The plots of candidate ``key`` (built by ``app.plots.explanation_figures``)."""
        with self._plot_folder:
            while len(self.gui_plots) < len(figures):
                self.gui_plots.append(self.client.gui.add_plotly(figures[len(self.gui_plots)], aspect=1.6))
        for plot, figure in zip(self.gui_plots, figures):
            plot.figure = figure
            plot.visible = True
        for plot in self.gui_plots[len(figures):]:
            plot.visible = False
        self.plotted_key = key
