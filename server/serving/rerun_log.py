"""The fleet in Rerun, from the server side (``tacforcing serve --rerun-save F.rrd / --rerun-connect URL``).

Rerun itself is imported by :mod:`.rerun_writer` only, which the app makes when a recording is asked
for and hands to the observer (the writer reads this module's events; this module never imports it). Off the hot path:
:class:`RerunObserver` runs on the request's thread and only puts a small event (the reply, which the
session keeps anyway, and a copy of the touch maps) into a bounded queue; one background thread makes
every Rerun call. A full queue drops the event and counts it (``tacforcing_rerun_dropped_total``).

One entity subtree per session that was served a block:

    sessions/<id>/tactile/<fingertip>/{normal, shear, slip}   touch maps as received
    sessions/<id>/actions                                     each block as served (series a0 … a<d-1>)
    sessions/<id>/schedule/{block_index, chunk_id}            the block served and its chunk
    sessions/<id>/schedule/flow_time                          λ of block 1 … K after the block (series "block k")
    sessions/<id>/timing/{queue_ms, compute_ms, total_ms, batch_size}   the reply's Timing
    sessions/<id>/events                                      chunk starts, retries, refusals, end
    server/events                                             refusals of requests without a known session

Timelines: ``time`` (seconds since the server started) and ``step`` (the session's control step of
each action, counting every block served to it). The blueprint has a "fleet" tab (server time and
block index of every session, every event) and a tab per session, newest first, re-sent as sessions
appear.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tacforcing.client.protocol.errors import Code
from tacforcing.client.protocol.messages import (
    Block,
    EndSession,
    EndSessionReply,
    PushTactile,
    Reply,
    Request,
    StartChunk,
)
from tacforcing.server.serving.options import RerunOptions

log = logging.getLogger("tacforcing.serve")


class ServedConfig(Protocol):
    num_blocks: int
    action_dim: int
    num_fingertips: int


@dataclass(frozen=True, slots=True)
class Served:
    at: float  # time.perf_counter() when the reply was built
    transport: str
    kind: str  # "start" or "push"
    block: Block
    tactile: np.ndarray | None  # a copy of the request's touch maps (None on a replay)


@dataclass(frozen=True, slots=True)
class Refused:
    at: float
    transport: str
    kind: str
    session_id: str
    code: Code


@dataclass(frozen=True, slots=True)
class Ended:
    at: float
    session_id: str


Event = Served | Refused | Ended


class Writer(Protocol):
    def write(self, event: Event) -> None: ...

    def close(self) -> None: ...


_STOP = object()


class RerunObserver:
    """The :class:`~tacforcing.server.serving.observe.Observer` that records to Rerun off the hot path."""

    def __init__(self, opt: RerunOptions, writer: Writer) -> None:
        self.opt = opt
        self.writer: Writer = writer
        self.queue: queue.Queue[object] = queue.Queue(max(1, opt.queue_size))
        self.dropped = 0  # events the full queue refused
        self.written = 0
        self.failures = 0
        self._count = threading.Lock()
        self._closed = False
        self._thread = threading.Thread(target=self._drain, name="rerun-recorder", daemon=True)
        self._thread.start()

    def describe(self) -> str:
        sinks = [str(s) for s in (self.opt.save, self.opt.connect) if s is not None]
        return f"rerun: every session recorded to {' and '.join(sinks)} (queue {self.queue.maxsize} events)"

    # ---------------------------------------------------------------- Observer (request threads)
    def replied(self, transport: str, request: Request, reply: Reply) -> None:
        if isinstance(reply, Block):
            kind = "start" if isinstance(request, StartChunk) else "push"
            touch = request.tactile if isinstance(request, (StartChunk, PushTactile)) else None
            copied = None if touch is None or reply.replayed else np.array(touch, np.float32)
            self._put(Served(time.perf_counter(), transport, kind, reply, copied))
        elif isinstance(reply, EndSessionReply):
            self._put(Ended(time.perf_counter(), reply.session_id))

    def failed(self, transport: str, request: Request | None, code: Code) -> None:
        sid = request.session_id if isinstance(request, (StartChunk, PushTactile, EndSession)) else ""
        kind = "Undecodable" if request is None else type(request).__name__
        self._put(Refused(time.perf_counter(), transport, kind, sid, code))

    def _put(self, event: Event) -> None:
        try:
            self.queue.put_nowait(event)
        except queue.Full:  # never wait: a block is due at the robot
            with self._count:
                self.dropped += 1

    # ---------------------------------------------------------------- recording thread
    def _drain(self) -> None:
        while (event := self.queue.get()) is not _STOP:
            try:
                self.writer.write(event)  # type: ignore[arg-type]
                self.written += 1
            except Exception:  # a recording problem must not end the recording thread
                self.failures += 1
                if self.failures == 1:
                    log.exception("rerun: an event could not be recorded (later failures are only counted)")

    def close(self, timeout_s: float = 10.0) -> None:
        """Record what is queued (waiting up to ``timeout_s``), flush and close the recording (idempotent)."""
        if self._closed:
            return
        self._closed = True
        deadline = time.monotonic() + timeout_s
        if self._thread.is_alive():
            with contextlib.suppress(queue.Full):  # a stalled thread: give up at the deadline
                self.queue.put(_STOP, timeout=timeout_s)
            self._thread.join(max(0.0, deadline - time.monotonic()))
        if self._thread.is_alive():
            log.warning("rerun: the recording thread did not finish in %g s; closing anyway", timeout_s)
        try:
            self.writer.close()
        except Exception as exc:  # e.g. no viewer at --rerun-connect: the server still stops
            log.warning("rerun: the recording could not be flushed: %s", exc)
        level = logging.WARNING if self.dropped or self.failures else logging.INFO
        log.log(
            level,
            "rerun: %d events recorded, %d dropped (queue full), %d failed",
            self.written,
            self.dropped,
            self.failures,
        )
