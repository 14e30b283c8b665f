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
