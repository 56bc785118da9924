"""Torch intra-op threads by the size of a model call.

A lone session's matrices are small: split over two threads a push of one session ran 0.87x as
fast on our 2-core machine, one of 8 sessions 1.10x and one of 16 1.21x faster (``tacforcing bench
model``, ``threads_step``, with ``OMP_WAIT_POLICY=PASSIVE`` as ``serve`` runs). So a call below
``parallel_from`` sessions runs on one thread and a larger one on every thread the server was given.
The count is set on the thread that runs the call: OpenMP keeps it per thread, and the batcher's
leader can be any listener's thread.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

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

    @contextlib.contextmanager
    def running(self, sessions: int) -> Iterator[None]:
        """The call's thread count on this thread, and the caller's back afterwards: the caller may
        be user code (``tacforcing eval`` serves in process), whose later torch work must not be
        left on one thread."""
        before, wanted = torch.get_num_threads(), self.threads_for(sessions)
        if before == wanted:
            yield
            return
        torch.set_num_threads(wanted)
        try:
            yield
        finally:
            torch.set_num_threads(before)
