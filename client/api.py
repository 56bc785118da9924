"""The client's public vocabulary: the wire messages and errors (from :mod:`tacforcing.client.protocol`,
one definition for both sides of the wire) and the transport protocol every connection implements."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Block, ServerInfo, StartChunk, Timing

StartRequest = StartChunk  # the client's name for a StartChunk request (same type)

__all__ = ["Block", "Code", "PolicyError", "PolicyTransport", "ServerInfo", "StartRequest", "Timing"]


@runtime_checkable
class PolicyTransport(Protocol):
    """One connection to a policy server. Every call takes its own deadline and raises
    :class:`PolicyError` (never a transport exception). Calls come from one thread at a time.
    Implementations: :class:`~tacforcing.client.grpc_transport.GrpcTransport`,
    :class:`~tacforcing.client.zmq_transport.ZmqTransport`; an in-process one can wrap ``PolicyCore``.
    """

    def server_info(self, timeout_s: float) -> ServerInfo: ...

    def start_chunk(self, request: StartChunk, timeout_s: float) -> Block: ...

    def push_tactile(
        self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None, timeout_s: float
    ) -> Block: ...

    def end_session(self, session_id: str, timeout_s: float) -> int: ...

    def close(self) -> None: ...
