"""The client's public vocabulary: server info, blocks, errors and the transport protocol.

Plain dataclasses. The server core uses ``ServerInfo`` and ``Timing`` from here as they are (one
definition for both sides of the wire); its ``BlockReply`` has ``Block``'s fields but ``rtt_s``, so an
in-process transport that calls ``PolicyCore.handle`` directly converts field by field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from tacforcing.client.protocol.tensors import Jpeg

# The server's error codes (gRPC status names; the same strings over ZeroMQ).
INVALID_ARGUMENT = "INVALID_ARGUMENT"
NOT_FOUND = "NOT_FOUND"
FAILED_PRECONDITION = "FAILED_PRECONDITION"
RESOURCE_EXHAUSTED = "RESOURCE_EXHAUSTED"
UNAVAILABLE = "UNAVAILABLE"
UNAUTHENTICATED = "UNAUTHENTICATED"
DEADLINE_EXCEEDED = "DEADLINE_EXCEEDED"
INTERNAL = "INTERNAL"
# Client-side only: the server answered, but not with what this robot can use.
INCOMPATIBLE = "INCOMPATIBLE"


class PolicyError(Exception):
    """A failed policy call: ``code`` is one of the names above, ``message`` one line."""

    def __init__(self, code: str, message: str = "") -> None:
        super().__init__(f"{code}: {message}" if message else code)
        self.code, self.message = code, message

    @property
    def retryable(self) -> bool:
        """Worth repeating with the same sequence number (the server may answer from its cache)."""
        return self.code == UNAVAILABLE


@dataclass(frozen=True)
class ServerInfo:
    """What the server serves (``GetServerInfo``). ``cameras`` maps name -> (h, w, 3) uint8 RGB."""

    protocol_version: str
    model_id: str
    mode: str
    horizon: int  # H = K * B
    num_blocks: int  # K
    block_size: int  # B
    steps_per_block: int  # S
    action_dim: int
    control_hz: float
    cameras: dict[str, tuple[int, int, int]]
    proprio_shape: tuple[int, ...]
    tactile_shape: tuple[int, ...]  # (M, C, h, w) float32, physical units
    tactile_on_start: bool
    tactile_on_push: bool
    image_encodings: tuple[str, ...]  # "raw", "jpeg"
    max_message_bytes: int
    max_sessions: int
    session_ttl_s: float
    max_session_age_s: float
    max_instruction_bytes: int
    device: str = ""
    active_sessions: int = 0
    schedule_window: int = 0  # w; 0 = not reported (an older server: the paper schedule, w = K)


@dataclass(frozen=True)
class Timing:
    """Where the server spent the reply's time, microseconds (``total_us`` excludes the transport)."""

    queue_us: int = 0
    compute_us: int = 0
    total_us: int = 0
    batch_size: int = 0


@dataclass(frozen=True)
class Block:
    """One block of B actions: ``actions`` float32 (B, d_a) in robot units, ``block_index`` 1..K."""

    session_id: str
    sequence: int
    chunk_id: int
    block_index: int
    first_step: int  # control step of actions[0] within the chunk
    actions: np.ndarray
    last_block: bool
    seed: int
    replayed: bool = False
    timing: Timing = field(default_factory=Timing)
    rtt_s: float = 0.0  # measured by the client: request sent -> reply decoded (last attempt)


@dataclass(frozen=True)
class StartRequest:
    """A StartChunk: ``images`` per camera, uint8 (h, w, 3) arrays or still-encoded :class:`Jpeg`."""

    session_id: str  # "" opens a new session
    sequence: int
    images: dict[str, np.ndarray | Jpeg]
    proprio: np.ndarray
    instruction: str
    tactile: np.ndarray | None
    seed: int | None = None


@runtime_checkable
class PolicyTransport(Protocol):
    """One connection to a policy server. Every call takes its own deadline and raises
    :class:`PolicyError` (never a transport exception). Calls come from one thread at a time.
    Implementations: :class:`~tacforcing.client.grpc_transport.GrpcTransport`,
    :class:`~tacforcing.client.zmq_transport.ZmqTransport`; an in-process one can wrap ``PolicyCore``.
    """

    def server_info(self, timeout_s: float) -> ServerInfo: ...

    def start_chunk(self, request: StartRequest, timeout_s: float) -> Block: ...

    def push_tactile(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None,
                     timeout_s: float) -> Block: ...

    def end_session(self, session_id: str, timeout_s: float) -> int: ...

    def close(self) -> None: ...
