"""The model work of one request, as the core hands it to the batcher: a chunk start or a push's step.

Plain classes with slots, not dataclasses: one is built for every request, and a lone one never
needs its ``wake`` lock (made when the job queues).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from enum import Enum

import numpy as np

from tacforcing.client.protocol.messages import Timing
from tacforcing.server.model import StreamState

Result = tuple[StreamState, np.ndarray, Timing]


class Kind(Enum):
    """Which request a job, a pending reply or a session's last reply came from."""

    START = "start"  # StartChunk: encode the context, run the chunk's first block
    PUSH = "push"  # PushTactile: step the retained chunk with the new touch


class Job:
    """One model request. After :meth:`~.batcher.MicroBatcher.run_all` it holds either ``result``
    or ``error``."""

    __slots__ = ("deadline", "enqueued", "wake", "result", "error", "owner", "on_done", "reported")
    kind: Kind
    tactile: np.ndarray | None

    def __init__(self, deadline: float | None) -> None:
        self.deadline = deadline
        self.enqueued = time.perf_counter()
        self.wake: threading.Lock | None = None  # locked while queued; released: result ready, or lead
        self.result: Result | None = None
        self.error: BaseException | None = None
        self.owner = 0  # the thread that submitted it (run_all)
        self.on_done: Callable[[Job], None] | None = None  # run on the owner's thread, once, when done
        self.reported = False

    @property
    def done(self) -> bool:
        return self.result is not None or self.error is not None


class StartJob(Job):
    """A chunk start: the observation (validated), its touch and the chunk's noise seed."""

    __slots__ = ("obs", "tactile", "seed")
    kind = Kind.START

    def __init__(self, obs: dict, tactile: np.ndarray | None, seed: int, deadline: float | None) -> None:
        super().__init__(deadline)
        self.obs, self.tactile, self.seed = obs, tactile, seed


class StepJob(Job):
    """A push: the session's retained chunk state and the touch felt during the block just played."""

    __slots__ = ("state", "tactile")
    kind = Kind.PUSH

    def __init__(self, state: StreamState, tactile: np.ndarray | None, deadline: float | None) -> None:
        super().__init__(deadline)
        self.state, self.tactile = state, tactile
