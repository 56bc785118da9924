"""Waiting for a control tick. An OS sleep wakes late by the timer slack and the scheduler's wake-up
latency (milliseconds on a loaded machine, enough to stretch a 33 ms tick past itself), so the loop
sleeps until just before the tick and spends the rest yielding: the thread is then already running
when the tick comes."""

from __future__ import annotations

import os
import time
from collections.abc import Callable

SPIN_S = 0.002  # the last stretch before a tick, yielded away rather than slept


def sleep_until(deadline: float, done: Callable[[], bool] | None = None) -> bool:
    """Return at ``deadline`` (``time.monotonic()`` seconds; at once if it has passed), or as soon as
    ``done()`` is true in the yielded stretch. True when ``done`` ended the wait before the deadline
    (what comes after it is late, whatever it is)."""
    remaining = deadline - time.monotonic()
    if remaining > SPIN_S:
        time.sleep(remaining - SPIN_S)
    while time.monotonic() < deadline:
        if done is not None and done():
            return True
        os.sched_yield()  # a system call: the CPU and the GIL go to whoever is runnable
    return False
