"""An in-process transport: the robot client's ``PolicyTransport`` calling ``PolicyCore.handle`` directly.

Same validation, sessions, sequence rules and batcher as gRPC and ZeroMQ — only the bytes on the
wire are skipped, so evaluation sweeps run at simulator speed and match the networked result.
"""

from __future__ import annotations

import time
from dataclasses import fields

import numpy as np

from tacforcing.client.api import Block, PolicyError, ServerInfo, StartRequest
from tacforcing.server.serving import messages as m
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.errors import ServingError


class InProcessTransport:
    def __init__(self, core: PolicyCore) -> None:
        self.core = core

    def _call(self, request: m.Request, timeout_s: float) -> m.Reply:
        try:
            return self.core.handle(request, m.CallContext(deadline=time.monotonic() + timeout_s))
        except ServingError as exc:
            raise PolicyError(exc.code.value, exc.message) from None

    def _block(self, reply: m.BlockReply, sent: float) -> Block:
        shallow = {f.name: getattr(reply, f.name) for f in fields(reply)}  # timing stays a Timing
        return Block(**shallow, rtt_s=time.perf_counter() - sent)

    def server_info(self, timeout_s: float) -> ServerInfo:
        return self._call(m.GetServerInfo(), timeout_s)  # the core's ServerInfo is the client's type

    def start_chunk(self, request: StartRequest, timeout_s: float) -> Block:
        sent = time.perf_counter()
        reply = self._call(m.StartChunk(request.session_id, request.sequence, dict(request.images), request.proprio,
                                        request.instruction, request.tactile, request.seed), timeout_s)
        return self._block(reply, sent)

    def push_tactile(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None,
                     timeout_s: float) -> Block:
        sent = time.perf_counter()
        return self._block(self._call(m.PushTactile(session_id, sequence, chunk_id, tactile), timeout_s), sent)

    def end_session(self, session_id: str, timeout_s: float) -> int:
        return self._call(m.EndSession(session_id), timeout_s).freed_bytes

    def close(self) -> None:
        pass
