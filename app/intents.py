"""What a client asks for: one record per intent (no viser).

A widget's callback only builds one of these from the value the client sent and hands
it to its session, which checks it (``Session.require`` and ``app.validate``), applies it
to the client's state and re-renders. Values are carried as sent (``object``): nothing
here trusts them. The session handles ``Foo`` in ``Session.on_foo`` (see ``handler_name``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Intent:
    """Base of every client intent."""

    @classmethod
    def handler_name(cls) -> str:
        """The session method that handles this intent: ``OpenScene`` -> ``on_open_scene``."""
        return "on_" + re.sub(r"(?<!^)(?=[A-Z])", "_", cls.__name__).lower()


def all_intents() -> list[type[Intent]]:
    """Every intent class, in definition order."""
    return list(Intent.__subclasses__())


# ---------------------------------------------------------------- scene and planner (view)


@dataclass(frozen=True)
class OpenScene(Intent):
    name: object


@dataclass(frozen=True)
class SetDepthFiltered(Intent):
    value: object


@dataclass(frozen=True)
class SetMedian(Intent):
    value: object


@dataclass(frozen=True)
class SetFill(Intent):
    value: object


@dataclass(frozen=True)
class SetShowFrustum(Intent):
    value: object


@dataclass(frozen=True)
class SetRectTop(Intent):
    """How many of the CNN planner's rectangles the Images panel draws (``app.rect_overlay.TOP_OPTIONS``)."""

    value: object


@dataclass(frozen=True)
class FrameObjects(Intent):
    """Move this client's camera to frame the scene's objects."""


@dataclass(frozen=True)
class FrameSelection(Intent):
    """Move this client's camera to frame the selected candidate."""


@dataclass(frozen=True)
class SetRanker(Intent):
    name: object


@dataclass(frozen=True)
class SetPlanner(Intent):
    """Plan the scene with another registry planner (edge pairs, the GPA flow or one GPA mode)."""

    name: object


@dataclass(frozen=True)
class Replan(Intent):
    """Run the planner again with the sample size and seed as typed (costs off the defaults).

    ``sample_size`` and ``seed`` are the boxes' texts when Re-plan (or Enter) was pressed;
    None keeps the state's value.
    """

    sample_size: object = None
    seed: object = None


@dataclass(frozen=True)
class TypePlanner(Intent):
    """The Sample size or Seed box changed: the texts of both boxes, not yet applied.

    The line under Re-plan echoes them, so the page shows what the server will plan at.
    """

    sample_size: object = None
    seed: object = None


# ---------------------------------------------------------------- colour, filters, selection (view)


@dataclass(frozen=True)
class SetColorBy(Intent):
    name: object


@dataclass(frozen=True)
class SetTopN(Intent):
    value: object  # as typed
    submitted: bool = False  # Enter pressed: text that is not a whole number gets a notice too


@dataclass(frozen=True)
class SetRangeFeature(Intent):
    name: object


@dataclass(frozen=True)
class SetRange(Intent):
    value: object


@dataclass(frozen=True)
class SetRangeTyped(Intent):
    """The range filter's minimum and maximum as typed in its boxes (applied on Enter)."""

    lo: object
    hi: object


@dataclass(frozen=True)
class TypeRange(Intent):
    """The Range min or max box changed: the texts of both boxes, not yet applied (Enter applies)."""

    lo: object
    hi: object


@dataclass(frozen=True)
class SetDensity(Intent):
    value: object


@dataclass(frozen=True)
class SetLabelFilter(Intent):
    value: object


@dataclass(frozen=True)
class SetHidePrefiltered(Intent):
    value: object


@dataclass(frozen=True)
class SetOrder(Intent):
    value: object


@dataclass(frozen=True)
class Step(Intent):
    direction: int  # +1 next, -1 previous (set by the server's widget, not the client)


@dataclass(frozen=True)
class NextUnlabeled(Intent):
    pass


@dataclass(frozen=True)
class SelectIndex(Intent):
    index: object  # the clicked glyph instance


@dataclass(frozen=True)
class JumpToKey(Intent):
    key: object


# ---------------------------------------------------------------- labeling (writes)


@dataclass(frozen=True)
class Label(Intent):
    value: int  # 0, 1 or 2 (set by the server's widget)


@dataclass(frozen=True)
class ClearLabel(Intent):
    pass


@dataclass(frozen=True)
class Undo(Intent):
    pass


@dataclass(frozen=True)
class Redo(Intent):
    pass


@dataclass(frozen=True)
class Prelabel(Intent):
    pass


@dataclass(frozen=True)
class SetAdvance(Intent):
    value: object


@dataclass(frozen=True)
class Train(Intent):
    save: object = "best held-out"  # the "Save" dropdown's value: a ranker, or the best held-out


# ---------------------------------------------------------------- who is labeling (view)


@dataclass(frozen=True)
class AskLabeler(Intent):
    pass


@dataclass(frozen=True)
class SignIn(Intent):
    name: object
    token: object = None  # the sign-in dialog's token box, when the server has a token


@dataclass(frozen=True)
class SubmitToken(Intent):
    token: object


# ---------------------------------------------------------------- sharing


@dataclass(frozen=True)
class SetPresent(Intent):
    value: object


@dataclass(frozen=True)
class SetFollow(Intent):
    value: object


# ---------------------------------------------------------------- simulation and replay


@dataclass(frozen=True)
class RunSim(Intent):
    play: bool = False  # set by the server's widget: Space plays the replay once; the button waits for Play


@dataclass(frozen=True)
class SetAdjust(Intent):
    """Adjust the best candidates (seed 004): ``off``, ``local`` or ``global``."""

    value: object


@dataclass(frozen=True)
class SetAdjustView(Intent):
    """The view the adjustment runs on: the scene's cloud or the hand camera."""

    value: object


@dataclass(frozen=True)
class SetSimMode(Intent):
    value: object


@dataclass(frozen=True)
class SetStoreSim(Intent):
    value: object


@dataclass(frozen=True)
class PlayPause(Intent):
    pass


@dataclass(frozen=True)
class ScrubReplay(Intent):
    frame: object


@dataclass(frozen=True)
class SetSpeed(Intent):
    value: object


@dataclass(frozen=True)
class ClearReplay(Intent):
    pass
