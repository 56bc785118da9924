"""An in-process transport: the robot client's ``PolicyTransport`` calling ``PolicyCore.handle`` directly.

Same validation, sessions, sequence rules and batcher as gRPC and ZeroMQ — only the bytes on the
wire are skipped, so evaluation sweeps run at simulator speed and match the networked result. The
core speaks the wire vocabulary (:mod:`tacforcing.client.protocol.messages`), so nothing is converted.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from tacforcing.client.protocol.messages import (
    Block,
    EndSession,
    GetServerInfo,
    PushTactile,
    Reply,
    Request,
    ServerInfo,
    StartChunk,
)
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.messages import CallContext


class InProcessTransport:
    def __init__(self, core: PolicyCore) -> None:
        self.core = core

    def _call(self, request: Request, timeout_s: float) -> Reply:
        return self.core.handle(request, CallContext(deadline=time.monotonic() + timeout_s))

    def _block(self, request: Request, timeout_s: float) -> Block:
        sent = time.perf_counter()
        reply = self._call(request, timeout_s)
        assert isinstance(reply, Block)
        return replace(reply, rtt_s=time.perf_counter() - sent)

    def server_info(self, timeout_s: float) -> ServerInfo:
        info = self._call(GetServerInfo(), timeout_s)
        assert isinstance(info, ServerInfo)
        return info

    def start_chunk(self, request: StartChunk, timeout_s: float) -> Block:
        return self._block(request, timeout_s)

    def push_tactile(
        self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None, timeout_s: float
    ) -> Block:
        return self._block(PushTactile(session_id, sequence, chunk_id, tactile), timeout_s)

    def end_session(self, session_id: str, timeout_s: float) -> int:
        return self._call(EndSession(session_id), timeout_s).freed_bytes  # type: ignore[union-attr]

    def close(self) -> None:
        pass
