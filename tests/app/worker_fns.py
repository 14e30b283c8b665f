"""Module-level functions for tests that run code in the sim pool's worker processes."""

from __future__ import annotations

import os
import time


def sleep_then_pid(seconds: float) -> int:
    """Sleep, then return this worker's process id."""
    time.sleep(seconds)
    return os.getpid()
