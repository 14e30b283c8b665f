"""The CNN planner's grasp rectangles on the colour image (issue 16 §4), no viser.

When the shown candidates come from the ``cnn`` planner, the Images panel draws its
rectangles (seed 002's ``(x, y, θ, h, w)``, rebuilt from the candidates' ``cnn:`` keys) on
the colour image: the best ``top`` of them in the rank order, the selected one highlighted.
Where the scene folder carries labeled rectangles (``cpos.txt`` / ``cneg.txt`` beside
``scene.json``, Cornell's corner files in colour-image pixels: ``grasplab cnn label`` writes
sim-labeled ones, and Cornell's own files can be copied there), a second image beside it
shows them (positives and negatives), and the legend says whether the top-1 rectangle is
correct by the Cornell rectangle metric.

Rectangles are drawn with OpenCV on the image already downsized for the panel (lines stay
one or two pixels wide whatever the camera's resolution); the jaws (the two short sides,
where the fingers go) are drawn thicker than the closing-axis sides.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from core.cnn.rectangles import Rectangles

CNN_PLANNER = "cnn"  # core.cnn.planner.PLANNER_NAME (not imported: the app starts without torch's modules)
TOP_OPTIONS = ("top 1", "top 5", "top 10", "top 20", "all")  # the "CNN rectangles" dropdown
DEFAULT_TOP = "top 5"
POSITIVE_FILE = "cpos.txt"  # labeled rectangles in a scene folder (Cornell corner lines, px)
NEGATIVE_FILE = "cneg.txt"
Colour = tuple[int, int, int]


@dataclass(frozen=True)
class RectStyle:
    """Colours (RGB) and line widths (px on the panel image) of the drawn rectangles."""

    predicted: Colour = (255, 190, 0)  # amber: the top-N predicted
    selected: Colour = (255, 0, 255)  # magenta: the selected candidate's rectangle
    positive: Colour = (0, 230, 0)  # labeled graspable
    negative: Colour = (230, 30, 30)  # labeled not graspable
    side: int = 1  # the closing-axis sides
    jaw: int = 2  # the two short sides (where the fingers go)
    selected_extra: int = 1  # the selected rectangle's lines are this much wider

    def __post_init__(self) -> None:
        for name in ("side", "jaw"):
            if getattr(self, name) < 1:
                raise ValueError(f"RectStyle.{name}: expected a line width >= 1 px, got {getattr(self, name)}")


@dataclass(frozen=True, eq=False)
class LabeledRectangles:
    """A scene's labeled rectangles (colour-image px) and the files they came from."""

    positives: Rectangles
    negatives: Rectangles
    source: str  # e.g. "cpos.txt / cneg.txt"


def top_count(option: str, available: int) -> int:
    """How many rectangles a ``TOP_OPTIONS`` entry draws of ``available``."""
    if option == "all":
        return available
    return min(available, int(option.removeprefix("top ")))


def draw_rectangles(
    image: npt.NDArray[np.uint8], rectangles: Rectangles, colour: Colour, side: int = 1, jaw: int = 2,
    scale: float = 1.0,
) -> npt.NDArray[np.uint8]:
    """Draw rectangles into ``image`` (in place) and return it.

    Args:
        image: (H, W, 3) uint8 RGB.
        rectangles: in the pixels of the image they were predicted on.
        colour: RGB.
        side: line width of the closing-axis sides (p0 → p1, p2 → p3), px.
        jaw: line width of the jaw sides (p1 → p2, p3 → p0), px.
        scale: ``image`` px per rectangle px (the panel image is downsized).
    """
    import cv2

    if not len(rectangles):
        return image
    corners = np.rint(rectangles.corners() * scale).astype(np.int32)  # (N, 4, 2) (u, v)
    colour = tuple(int(c) for c in colour)
    for quad in corners:
        for start, width in ((0, side), (1, jaw), (2, side), (3, jaw)):
            a, b = quad[start], quad[(start + 1) % 4]
            cv2.line(image, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), colour, width, cv2.LINE_8)
    return image


def predicted_rectangles(keys: npt.ArrayLike) -> Rectangles:
    """The rectangles of ``cnn:u,v,θ,h,w`` candidate keys (no network: the key is the rectangle)."""
    from core.cnn.planner import rectangles_from_keys

    return rectangles_from_keys([str(k) for k in np.asarray(keys).reshape(-1)])


_LABELED_CACHE: dict[tuple[str, float, float], LabeledRectangles | None] = {}


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return -1.0


def labeled_rectangles(folder: str | os.PathLike[str] | None) -> LabeledRectangles | None:
    """The labeled rectangles of a scene folder (``cpos.txt``, optional ``cneg.txt``), or None.

    Read again when either file changes. Raises ``CornellFormatError`` naming the file and
    the line of a malformed rectangle.
    """
    from core.cnn.cornell import read_rectangles
    from core.cnn.rectangles import Rectangles

    if folder is None or not Path(folder).is_dir():
        return None
    positive, negative = Path(folder) / POSITIVE_FILE, Path(folder) / NEGATIVE_FILE
    key = (str(Path(folder).resolve()), _mtime(positive), _mtime(negative))
    if key not in _LABELED_CACHE:
        if not positive.is_file():
            found = None
        else:
            negatives = read_rectangles(negative) if negative.is_file() else Rectangles.empty()
            source = POSITIVE_FILE + (f" / {NEGATIVE_FILE}" if negative.is_file() else "")
            found = LabeledRectangles(read_rectangles(positive), negatives, source)
        if len(_LABELED_CACHE) > 64:
            _LABELED_CACHE.clear()
        _LABELED_CACHE[key] = found
    return _LABELED_CACHE[key]


@dataclass(frozen=True, eq=False)
class RectImages:
    """What the Images panel shows for a CNN run."""

    predicted: npt.NDArray[np.uint8]  # (h, w, 3) the colour image with the predicted rectangles
    labeled: npt.NDArray[np.uint8] | None  # the same image with the labeled ones, or None
    legend: str  # markdown


def _colour_name(colour: Colour) -> str:
    return "#{:02x}{:02x}{:02x}".format(*colour)


def rectangle_images(
    panel_rgb: npt.NDArray[np.uint8], scale: float, keys: npt.ArrayLike, order: npt.ArrayLike,
    selected: int | None, top: str, labeled: LabeledRectangles | None, style: RectStyle | None = None,
) -> RectImages:
    """The predicted image (top ``top`` in ``order``, the selected one on top) and the labeled one.

    Args:
        panel_rgb: (h, w, 3) the colour image as the panel shows it (downsized); not changed.
        scale: panel px per scene-image px.
        keys: (N,) the CNN candidates' keys.
        order: (N,) their rank order, best first.
        selected: index of the selected candidate, or None.
        top: one of ``TOP_OPTIONS``.
        labeled: the scene's labeled rectangles, or None.
        style: colours and widths.
    """
    from core.cnn.rectangles import jaccard, rectangle_matches

    style = style or RectStyle()
    order = np.asarray(order, dtype=np.intp).reshape(-1)
    rects = predicted_rectangles(keys)
    shown = order[: top_count(top, len(order))]
    predicted = draw_rectangles(panel_rgb.copy(), rects.subset(shown), style.predicted, style.side, style.jaw, scale)
    if selected is not None and 0 <= selected < len(rects):
        draw_rectangles(predicted, rects.subset([selected]), style.selected, style.side + style.selected_extra,
                        style.jaw + style.selected_extra, scale)
    lines = [
        f"**CNN rectangles**: the best {len(shown)} of {len(rects)} in amber ({_colour_name(style.predicted)}), "
        f"the selected one in magenta ({_colour_name(style.selected)}); thick sides are the jaws."
    ]
    labeled_image = None
    if labeled is not None:
        labeled_image = draw_rectangles(panel_rgb.copy(), labeled.negatives, style.negative, style.side, style.jaw, scale)
        draw_rectangles(labeled_image, labeled.positives, style.positive, style.side, style.jaw, scale)
        lines.append(
            f"**Labeled** ({labeled.source}): {len(labeled.positives)} graspable in green, "
            f"{len(labeled.negatives)} not in red."
        )
        if len(order):
            best = rects.subset(order[:1])
            correct = bool(rectangle_matches(best, labeled.positives)[0])
            iou = float(jaccard(best, labeled.positives).max()) if len(labeled.positives) else 0.0
            lines.append(
                f"Top-1 is {'**correct**' if correct else '**not correct**'} by the rectangle metric "
                f"(IoU > 25 % and angle < 30° with a positive; best IoU {100 * iou:.0f} %)."
            )
    return RectImages(predicted, labeled_image, "\n\n".join(lines))
