"""The thesis's visualiser (seed 001 §3.4, Figures 10–13) as plotly figures and an OpenCV image.

Inputs are ``app.records.Explanation`` records.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
import numpy.typing as npt
import plotly.graph_objects as go

if TYPE_CHECKING:
    from app.records import Explanation

OPERATOR_COLORS = {"sobel": "#1f77b4", "prewitt": "#ff7f0e", "roberts": "#2ca02c"}
PEAK_COLORS = ("#2ca02c", "#e6be1e")  # thesis Fig. 10: green = first peak, yellow = second
LINE_COLOR = "#8e44ad"  # the contact line (purple in Fig. 10)
PAIR_CROP_MARGIN = 40  # px of context around the pair in the 2D image
PAIR_IMAGE_WIDTH = 320  # px
PEAK_RAY_LENGTH = 14  # px, before upscaling
PLOT_MARGIN = {"l": 40, "r": 10, "t": 30, "b": 30}


def _layout(title: str, xaxis: str, yaxis: str) -> dict[str, Any]:
    return {
        "title": {"text": title, "font": {"size": 12}},
        "margin": PLOT_MARGIN,
        "xaxis": {"title": {"text": xaxis}},
        "yaxis": {"title": {"text": yaxis}},
        "legend": {"orientation": "h", "y": -0.35, "font": {"size": 9}},
        "showlegend": True,
        "height": 260,
    }


def _vline(x: float, color: str, dash: str = "solid", width: float = 1.0) -> dict[str, Any]:
    """A vertical line across the plot, as a layout shape."""
    return {
        "type": "line", "x0": x, "x1": x, "y0": 0, "y1": 1, "yref": "paper",
        "line": {"color": color, "dash": dash, "width": width},
    }


def _legend_line(name: str, color: str, dash: str = "solid", width: float = 1.0) -> dict[str, Any]:
    """A legend entry for a line drawn as a layout shape (shapes have no legend of their own)."""
    return {
        "type": "scatter", "x": [None], "y": [None], "mode": "lines", "name": name,
        "line": {"color": color, "dash": dash, "width": width}, "hoverinfo": "skip",
    }


SHAPE_LEGEND = (  # every line style the histograms draw as a shape
    ("1st peak", PEAK_COLORS[0], "dot", 1.0),
    ("2nd peak", PEAK_COLORS[1], "dot", 1.0),
    ("contact line", LINE_COLOR, "solid", 2.0),
    ("contact line + 180°", LINE_COLOR, "dash", 1.0),
)


def _figure(data: list[dict[str, Any]], layout: dict[str, Any]) -> go.Figure:
    # Built from plain dicts: constructing graph objects trace by trace (and add_vline)
    # costs tens of milliseconds per figure, which a click must not wait for.
    return go.Figure({"data": data, "layout": layout})


def histogram_figure(explanation: Explanation, image: str, contact: int) -> go.Figure:
    """The 36-bin orientation histograms of one contact's patch, per operator (Fig. 12).

    The two chosen peaks of each operator are dotted lines, the contact line's angle is
    a solid purple line (and its opposite, 180° away, dashed).
    """
    data, shapes = [], []
    for operator, weights in explanation.histograms[image].items():
        weights = np.asarray(weights, dtype=np.float64)[contact]
        centres = (np.arange(len(weights)) + 0.5) * 360.0 / len(weights)
        data.append({
            "type": "scatter", "x": centres.tolist(), "y": weights.tolist(), "mode": "lines", "name": operator,
            "line": {"color": OPERATOR_COLORS.get(operator)},
        })
        angles = explanation.peaks[image][operator].angles_deg[contact]
        shapes += [_vline(float(a), PEAK_COLORS[rank], "dot") for rank, a in enumerate(angles) if np.isfinite(a)]
    data += [_legend_line(*entry) for entry in SHAPE_LEGEND]
    line_angle = explanation.line_angle_deg % 360.0
    shapes.append(_vline(line_angle, LINE_COLOR, width=2.0))
    shapes.append(_vline((line_angle + 180.0) % 360.0, LINE_COLOR, "dash"))
    layout = _layout(f"c{contact + 1} {image} gradient orientations", "angle (deg)", "weight")
    layout["xaxis"].update(range=[0, 360], dtick=90)
    layout["shapes"] = shapes
    return _figure(data, layout)


def profile_figure(explanation: Explanation) -> go.Figure:
    """Depth and intensity along the contact line, jumps marked (Fig. 13)."""
    data = []
    for image, axis, color in (("depth", "y", "#1f77b4"), ("intensity", "y2", "#7f7f7f")):
        profile = explanation.profiles[image]
        values = profile.values
        data.append({
            "type": "scatter", "x": list(range(len(values))), "y": np.where(np.isfinite(values), values, None).tolist(),
            "mode": "lines", "name": image, "yaxis": axis, "line": {"color": color},
        })
        jumps = profile.jump_indices
        if jumps.size:
            data.append({
                "type": "scatter", "x": (jumps + 0.5).tolist(), "y": ((values[jumps] + values[jumps + 1]) / 2).tolist(),
                "mode": "markers", "yaxis": axis, "name": f"{image} jumps ({jumps.size})",
                "marker": {"symbol": "x", "size": 9, "color": "#d62728"},
            })
    layout = _layout("profiles along the contact line", "sample (c1 → c2)", "depth (m)")
    layout["yaxis2"] = {"title": {"text": "intensity"}, "overlaying": "y", "side": "right"}
    layout["yaxis"]["autorange"] = "reversed"  # nearer (smaller depth) is up, like a height profile
    return _figure(data, layout)


def explanation_figures(explanation: Explanation) -> list[go.Figure]:
    """All plots of the inspector, in display order."""
    figures = [profile_figure(explanation)]
    for image in ("depth", "intensity"):
        for contact in (0, 1):
            figures.append(histogram_figure(explanation, image, contact))
    return figures


def _ray(u: float, v: float, angle_deg: float, length: float) -> tuple[tuple[int, int], tuple[int, int]]:
    a = np.deg2rad(angle_deg)
    return (round(u), round(v)), (round(u + length * np.cos(a)), round(v + length * np.sin(a)))


def pair_image(explanation: Explanation, image: npt.NDArray[np.uint8] | None = None) -> npt.NDArray[np.uint8] | None:
    """The 2D image around the pair (Fig. 10): the contact line, the 10×10 patches and each
    contact's two dominant depth-gradient angles (green first, yellow second)."""
    rgb = image if image is not None else explanation.rgb
    if rgb is None:
        return None
    rgb = np.ascontiguousarray(rgb)
    px = explanation.contacts_px
    height, width = rgb.shape[:2]
    u0 = max(0, int(px[:, 0].min()) - PAIR_CROP_MARGIN)
    u1 = min(width, int(px[:, 0].max()) + PAIR_CROP_MARGIN)
    v0 = max(0, int(px[:, 1].min()) - PAIR_CROP_MARGIN)
    v1 = min(height, int(px[:, 1].max()) + PAIR_CROP_MARGIN)
    crop = rgb[v0:v1, u0:u1].copy()
    scale = PAIR_IMAGE_WIDTH / max(1, crop.shape[1])
    crop = cv2.resize(crop, (PAIR_IMAGE_WIDTH, max(1, round(crop.shape[0] * scale))), interpolation=cv2.INTER_NEAREST)
    local = (px - [u0, v0]) * scale
    half_patch = explanation.patches["depth"].shape[-1] / 2 * scale
    cv2.line(crop, tuple(local[0].astype(int)), tuple(local[1].astype(int)), (142, 68, 173), 2, cv2.LINE_AA)
    peaks = explanation.peaks["depth"]["sobel"].angles_deg
    for c in range(2):
        u, v = local[c]
        cv2.rectangle(
            crop, (int(u - half_patch), int(v - half_patch)), (int(u + half_patch), int(v + half_patch)), (40, 90, 255), 1
        )
        for rank, color in enumerate(((44, 160, 44), (230, 190, 30))):
            angle = peaks[c, rank]
            if np.isfinite(angle):
                start, end = _ray(u, v, float(angle), PEAK_RAY_LENGTH * scale)
                cv2.line(crop, start, end, color, 2, cv2.LINE_AA)
        cv2.circle(crop, (int(u), int(v)), 4, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.putText(crop, f"c{c + 1}", (int(u) + 6, int(v) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return crop
