"""Independent pieces of work on a few threads, for numpy and cKDTree code that releases the GIL."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

Result = TypeVar("Result")


def run_parts(parts: Sequence[Callable[[], Result]], threads: int | None = None) -> list[Result]:
    """``[part() for part in parts]`` on ``threads`` threads (default: one a part), the
    caller's among them: each takes the next part not yet taken, so a slow part does not hold
    up the others. The results in the parts' order; the first exception, in part order, is
    raised after every thread has ended. Threads per call (no pool) keep forked processes safe."""
    threads = len(parts) if threads is None else max(1, min(threads, len(parts)))
    results: list[Any] = [None] * len(parts)
    errors: list[BaseException | None] = [None] * len(parts)
    taken = itertools.count()  # next() on it is atomic under the GIL

    def run() -> None:
        while (k := next(taken)) < len(parts):
            try:
                results[k] = parts[k]()
            except BaseException as exc:  # re-raised in the caller's thread
                errors[k] = exc

    helpers = [threading.Thread(target=run, name=f"hand-fit-{k}", daemon=True) for k in range(threads - 1)]
    for thread in helpers:
        thread.start()
    try:
        run()
    finally:
        for thread in helpers:
            thread.join()
    for error in errors:
        if error is not None:
            raise error
    return results
