"""Torch intra-op threads by the size of a model call.

A lone session's matrices are small: split over two threads a push of one session ran 0.87x as
fast on a 2-core CPU, a push of 8 sessions 1.10x and of 16 1.21x faster (``tacforcing bench
model``, ``threads_step``, with ``OMP_WAIT_POLICY=PASSIVE`` as ``serve`` runs). So a call below
``parallel_from`` sessions runs on one thread and a larger one on every thread the server was given.
The count is set on the thread that runs the call: OpenMP keeps it per thread, and the batcher's
leader can be any listener's thread.
"""

from __future__ import annotations

import torch


class CallThreads:
    """``with threads.running(n):`` around a model call over ``n`` sessions; ``most``: the server's
    torch threads (default: what torch has now); ``parallel_from`` 0: every call uses ``most``."""

    def __init__(self, parallel_from: int, most: int | None = None) -> None:
        if parallel_from < 0:
            raise ValueError(f"parallel_from must be >= 0, not {parallel_from}")
        self.parallel_from = parallel_from
        self.most = max(1, most or torch.get_num_threads())

    def threads_for(self, sessions: int) -> int:
        if self.parallel_from == 0 or sessions >= self.parallel_from:
            return self.most
        return 1

    def running(self, sessions: int) -> _Running:
        """``with`` it around the call: the call's thread count on this thread, and the caller's
        back afterwards. The caller may be user code (``tacforcing eval`` serves in process), whose
        later torch work must not be left on one thread."""
        return _Running(self.threads_for(sessions))


class _Running:
    """The ``with`` block of :meth:`CallThreads.running` (a class: it wraps every model call, where a
    generator-based context manager measured 2.8 against 1.3 µs)."""

    __slots__ = ("_wanted", "_before")

    def __init__(self, wanted: int) -> None:
        self._wanted, self._before = wanted, 0

    def __enter__(self) -> None:
        before = torch.get_num_threads()
        if before != self._wanted:
            torch.set_num_threads(self._wanted)
            self._before = before

    def __exit__(self, *_: object) -> None:
        if self._before:
            torch.set_num_threads(self._before)
