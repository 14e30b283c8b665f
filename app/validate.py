"""Server-side checks of the values a client sends, against what its widget offered (no viser).

viser casts a value to the widget's type but enforces neither a dropdown's options nor a
number's bounds, so every value is checked here. A refused value raises ``Rejected``
(a ValueError naming the widget); the caller leaves its state as it was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

MAX_KEY_CHARS = 200  # a candidate key is ~30 characters


class Rejected(ValueError):
    """A client value outside what the widget offered."""


def choice(value: object, options: Sequence[str], widget: str) -> str:
    """``value`` if it is one of ``options``."""
    if not isinstance(value, str) or value not in options:
        shown = repr(value)[:40]
        raise Rejected(f"{widget}: {shown} is not one of the offered options")
    return value


def integer(value: object, lo: int, hi: int, widget: str) -> int:
    """``value`` as an int if it is a whole number in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise Rejected(f"{widget}: expected a whole number in {lo:,}..{hi:,}")
    if isinstance(value, float) and (not math.isfinite(value) or not value.is_integer()):
        raise Rejected(f"{widget}: expected a whole number in {lo:,}..{hi:,}")
    number = int(value)
    if not lo <= number <= hi:
        raise Rejected(f"{widget}: {number:,} is outside the allowed range {lo:,}..{hi:,}; kept the previous value")
    return number


def flag(value: object, widget: str) -> bool:
    """``value`` if it is a bool."""
    if not isinstance(value, bool):
        raise Rejected(f"{widget}: expected on or off")
    return value


def value_range(value: object, lo: float, hi: float, widget: str) -> tuple[float, float]:
    """A (low, high) pair of finite numbers, ordered, within [lo, hi] (clipped to it)."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise Rejected(f"{widget}: expected a (low, high) pair")
    low, high = value
    for number in (low, high):
        if isinstance(number, bool) or not isinstance(number, int | float) or not math.isfinite(number):
            raise Rejected(f"{widget}: expected finite numbers")
    if low > high:
        raise Rejected(f"{widget}: low {low:.4g} is above high {high:.4g}")
    return max(float(lo), float(low)), min(float(hi), float(high))


def key_text(value: object, widget: str) -> str:
    """A candidate key as typed (stripped, one line, bounded length)."""
    if not isinstance(value, str):
        raise Rejected(f"{widget}: expected text")
    text = value.strip()
    if not text:
        raise Rejected(f"{widget}: enter a candidate key, e.g. edge:312,118:355,120")
    if len(text) > MAX_KEY_CHARS or any(ch in text for ch in "\n\r\0"):
        raise Rejected(f"{widget}: expected a candidate key of at most {MAX_KEY_CHARS} characters")
    return text


def index(value: object, n: int, widget: str) -> int:
    """An instance index in [0, n)."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
        raise Rejected(f"{widget}: no candidate at index {str(value)[:20]}")
    return value


def _shown(number: float) -> str:
    return f"{int(number):,}" if float(number).is_integer() and abs(number) < 1e18 else f"{number:.6g}"


def is_number(value: object) -> bool:
    """Whether ``value`` reads as a number (typed text included), whatever its range."""
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    if isinstance(value, str):
        try:
            float(value.strip().replace(",", "").replace("_", ""))
        except ValueError:
            return False
        return True
    return False


def typed_number(
    value: object, lo: float, hi: float, widget: str, kept: float | None = None, whole: bool = True
) -> float:
    """A number typed in a text box (or sent as a number), checked against [lo, hi].

    Text such as ``"10,000"``, ``" 1e3 "`` or ``"0.05"`` is read as a number. Not a number →
    ``Rejected`` saying nothing changed; out of range (or not whole when ``whole``) →
    ``Rejected`` naming the allowed range and the value ``kept``.

    Returns:
        the number (an ``int`` when ``whole``).
    """
    allowed = f"{_shown(lo)}..{_shown(hi)}"
    keeping = f"; kept {_shown(kept)}" if kept is not None else "; nothing changed"
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise Rejected(f"{widget}: expected a number in {allowed}; nothing changed")
    if isinstance(value, str):
        text = value.strip().replace(",", "").replace("_", "")
        if not text:
            raise Rejected(f"{widget}: the box is empty; enter a number in {allowed}; nothing changed")
        try:
            number = float(text)
        except ValueError:
            raise Rejected(f"{widget}: {value.strip()[:30]!r} is not a number; nothing changed") from None
    else:
        number = float(value)
    if not math.isfinite(number):
        raise Rejected(f"{widget}: {str(value)[:30]!r} is not a finite number; nothing changed")
    if whole and not number.is_integer():
        raise Rejected(f"{widget}: {number:g} is not a whole number (allowed {allowed}){keeping}")
    if not lo <= number <= hi:
        raise Rejected(f"{widget}: {_shown(number)} is outside the allowed range {allowed}{keeping}")
    return int(number) if whole else number
