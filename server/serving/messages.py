"""Transport-free requests and replies of the core. Adapters convert wire messages to and from these.

Arrays are numpy; camera images may still be :class:`~tacforcing.client.protocol.tensors.Jpeg`
until validation decodes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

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
class Timing:
    queue_us: int = 0
    compute_us: int = 0
    total_us: int = 0
    batch_size: int = 0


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


@dataclass(frozen=True)
class ServerInfo:
    protocol_version: str
    model_id: str
    mode: str
    horizon: int
    num_blocks: int
    block_size: int
    steps_per_block: int
    action_dim: int
    control_hz: float
    cameras: dict[str, tuple[int, int, int]]  # name -> (h, w, 3) uint8
    proprio_shape: tuple[int, ...]
    tactile_shape: tuple[int, ...]
    tactile_on_start: bool
    tactile_on_push: bool
    image_encodings: tuple[str, ...]  # "raw", "jpeg"
    max_message_bytes: int
    max_sessions: int
    session_ttl_s: float
    max_session_age_s: float
    max_instruction_bytes: int
    device: str
    active_sessions: int


Request = GetServerInfo | StartChunk | PushTactile | EndSession
Reply = ServerInfo | BlockReply | EndSessionReply
