"""What a realtime episode changes in the process while it runs (undone at its end).

Measured on a kill -9 of the server under ``tacforcing run --realtime`` (tests/client/test_kill9.py):
with nothing else on the cores a tick still came 1–3 ms after its slot, stretching the robot's gap
past one 33 ms tick. Three causes, three settings:

- the cyclic garbage collector's full passes pause the thread for milliseconds at random ticks:
  automatic collection is off, and the loop collects the young generations itself
  (:func:`collect_young`) while it waits for a reply with time to spare;
- a worker thread running Python (a reconnect) holds the GIL for up to the 5 ms switch interval:
  the interval is 0.5 ms;
- other processes on the same cores delay the wake-up: with ``priority`` > 0 the loop's thread runs
  under SCHED_FIFO at that priority (Linux; needs CAP_SYS_NICE or root — without it a warning, and
  the episode runs at normal priority).

The collector and the switch interval belong to the process: when several loops run in one process
(several robots, a benchmark's fleet), the first section to begin saves them and the last to end
restores them, whatever order the sections end in.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import resource
import sys
import threading
from collections.abc import Iterator

log = logging.getLogger(__name__)
SWITCH_INTERVAL_S = 0.0005
MAX_PRIORITY = 99  # SCHED_FIFO's range on Linux is 1..99
_lock = threading.Lock()
_open = 0  # realtime sections running in this process
_saved: tuple[bool, float] = (True, 0.005)  # collector on?, switch interval: before the first one


@contextlib.contextmanager
def realtime_section(priority: int = 0) -> Iterator[None]:
    """Run the ``with`` body as a realtime episode (see the module); ``priority`` 0 keeps the
    scheduler as it is."""
    if not 0 <= priority <= MAX_PRIORITY:
        raise ValueError(f"realtime priority must be in 0..{MAX_PRIORITY}, got {priority}")
    scheduler = _raise_priority(priority) if priority else None
    _enter()
    try:
        yield
    finally:
        _leave()
        if scheduler is not None:
            os.sched_setscheduler(0, *scheduler)


def _enter() -> None:
    global _open, _saved
    with _lock:
        if _open == 0:
            _saved = (gc.isenabled(), sys.getswitchinterval())
            gc.disable()
            sys.setswitchinterval(min(_saved[1], SWITCH_INTERVAL_S))
        _open += 1


def _leave() -> None:
    global _open
    with _lock:
        _open -= 1
        if _open == 0:
            sys.setswitchinterval(_saved[1])
            if _saved[0]:
                gc.enable()


def collect_young() -> None:
    """Collect the garbage of the two young generations (well under a millisecond): call it where
    the loop has time to spare, since automatic collection is off in a realtime section."""
    if not gc.isenabled():
        gc.collect(1)


def thread_usage() -> tuple[int, int]:
    """The calling thread's involuntary context switches and page faults (minor + major) so far;
    (0, 0) where the system does not count per thread (RUSAGE_THREAD is Linux only)."""
    who = getattr(resource, "RUSAGE_THREAD", None)
    if who is None:
        return 0, 0
    usage = resource.getrusage(who)
    return usage.ru_nivcsw, usage.ru_minflt + usage.ru_majflt


def fifo_allowed() -> bool:
    """Whether this process may raise a thread to SCHED_FIFO (root or CAP_SYS_NICE): tried and undone."""
    before = _fifo(1)
    if before is not None:
        os.sched_setscheduler(0, *before)
    return before is not None


def _raise_priority(priority: int) -> tuple[int, os.sched_param] | None:
    """SCHED_FIFO for the calling thread; the policy to restore, or None (with a warning) where refused."""
    before = _fifo(priority)
    if before is None:
        log.warning("realtime priority %d refused (needs Linux and CAP_SYS_NICE); normal priority", priority)
    return before


def _fifo(priority: int) -> tuple[int, os.sched_param] | None:
    """Try SCHED_FIFO at ``priority`` for the calling thread; the policy before, or None if refused."""
    if not hasattr(os, "sched_setscheduler"):
        return None
    before = (os.sched_getscheduler(0), os.sched_getparam(0))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return None
    return before
