"""Transport-free requests and replies of the core. Adapters convert wire messages to and from these.

Arrays are numpy; camera images may still be :class:`~tacforcing.client.protocol.tensors.Jpeg`
until validation decodes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from tacforcing.client.api import ServerInfo, Timing  # one definition for both sides of the wire
from tacforcing.client.protocol.tensors import Jpeg


@dataclass(frozen=True)
class CallContext:
    """Per-call facts from the transport: the caller's deadline (``time.monotonic()`` seconds)."""

    deadline: float | None = None


@dataclass(frozen=True)
class GetServerInfo:
    pass


@dataclass(frozen=True)
class StartChunk:
    session_id: str
    sequence: int
    images: dict[str, np.ndarray | Jpeg]
    proprio: np.ndarray | None
    instruction: str
    tactile: np.ndarray | None
    seed: int | None = None


@dataclass(frozen=True)
class PushTactile:
    session_id: str
    sequence: int
    chunk_id: int
    tactile: np.ndarray | None


@dataclass(frozen=True)
class EndSession:
    session_id: str


@dataclass(frozen=True)
class BlockReply:
    session_id: str
    sequence: int
    chunk_id: int
    block_index: int
    first_step: int
    actions: np.ndarray  # float32 (B, d_a)
    last_block: bool
    seed: int
    replayed: bool = False
    timing: Timing = field(default_factory=Timing)

    def as_replay(self) -> BlockReply:
        return replace(self, replayed=True)


@dataclass(frozen=True)
class EndSessionReply:
    session_id: str
    freed_bytes: int


Request = GetServerInfo | StartChunk | PushTactile | EndSession
Reply = ServerInfo | BlockReply | EndSessionReply
