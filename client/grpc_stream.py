"""One open gRPC ``Stream`` call of the robot client: requests in, replies out, one at a time.

grpcio's response iterator has no per-message timeout, so a small watchdog thread cancels the call
when the request in flight passes its deadline; the transport then reports DEADLINE_EXCEEDED and
opens a new stream for the next request. The watchdog sleeps until the deadline of the request in
flight and is woken only when a request's deadline is earlier than the one it sleeps towards.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.routing import session_header

_END = None  # put on the request queue: the client half-closes the stream


class _Watchdog:
    def __init__(self, call: Any) -> None:
        self._call = call
        self._cond = threading.Condition(threading.Lock())
        self._deadline: float | None = None
        self._waking: float | None = None  # when the thread wakes next (None: not until notified)
        self._closed = False
        self.fired = False
        threading.Thread(target=self._run, name="grpc-stream-watchdog", daemon=True).start()

    def arm(self, deadline: float) -> None:
        with self._cond:
            self._deadline = deadline
            if self._waking is None or deadline < self._waking:
                self._cond.notify()

    def disarm(self) -> None:
        # No lock: one attribute store is atomic, and the thread reads the deadline once a turn
        # (it finds out when it next wakes: nothing to do then). Saves a lock round per request.
        self._deadline = None

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()

    def _run(self) -> None:
        with self._cond:
            while not self._closed:
                deadline = self._deadline  # once: disarm may clear it meanwhile
                if deadline is None:
                    self._waking = None
                    self._cond.wait()
                    continue
                left = deadline - time.monotonic()
                if left <= 0:
                    self.fired, self._deadline = True, None
                    self._call.cancel()
                    continue
                self._waking = deadline
                self._cond.wait(left)


class StreamCall:
    """A started ``Stream`` call on ``stub`` for the session ``session_id`` (sent as the stream's
    ``x-session-id`` metadata, which a proxy routes the whole stream by; "" = none); :meth:`ask`
    sends one request and returns its reply (raising ``grpc.RpcError`` when the stream broke or was
    cancelled at the deadline)."""

    def __init__(self, stub: Any, metadata: tuple = (), session_id: str = "") -> None:
        self.session_id = session_id
        self._requests: queue.SimpleQueue[pb.StreamRequest | None] = queue.SimpleQueue()
        headers = tuple(metadata or ()) + session_header(session_id)
        self._call = stub.Stream(iter(self._requests.get, _END), metadata=headers or None)
        self._watchdog = _Watchdog(self._call)

    @property
    def timed_out(self) -> bool:
        """The watchdog cancelled the call (the last request passed its deadline)."""
        return self._watchdog.fired

    def ask(self, request: pb.StreamRequest, timeout_s: float) -> pb.StreamReply:
        self._watchdog.arm(time.monotonic() + timeout_s)
        try:
            self._requests.put(request)
            return next(self._call)
        finally:
            self._watchdog.disarm()

    def close(self) -> None:
        self._requests.put(_END)
        self._call.cancel()
        self._watchdog.close()
