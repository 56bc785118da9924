"""The wire vocabulary: requests, replies and the server's self-description, as plain dataclasses.

Both sides use these types as they are: the robot client's transports decode into them, the
server's core takes and returns them, and each wire format has one codec with both directions
(:mod:`.proto_codec` for gRPC, :mod:`.msgpack_codec` for ZeroMQ). Arrays are numpy; a camera image
may be a still-encoded :class:`~tacforcing.client.protocol.tensors.Jpeg` until the server decodes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Protocol

import numpy as np

from tacforcing.client.protocol import PROTOCOL_VERSION
from tacforcing.client.protocol.tensors import Jpeg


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
    cameras: dict[str, tuple[int, ...]]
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
    # Optional on the ZeroMQ wire (protos/ZMQ_SPEC.md): a map without them reads these defaults.
    device: str = ""
    active_sessions: int = 0
    schedule_window: int = 0  # w (1…K): block k is denoised over block-progress [max(0, k−w), k]
    context_encoder: str = ""  # "scratch" or "hf:FOLDER" (a pretrained VLM)
    replica_id: str = ""  # this server process's name (tells replicas behind a proxy apart)
    reads_last_action: bool = False  # the model starts each chunk from StartChunk.last_action

    @property
    def image_size(self) -> int:
        """The side of the (square) camera frames the model takes: a robot's ``image_size``."""
        return int(next(iter(self.cameras.values()))[0])


class ServedModel(Protocol):
    """What a model configuration tells the handshake (``ModelConfig`` has these attributes)."""

    mode: str
    num_blocks: int
    block_size: int
    steps_per_block: int
    action_dim: int
    control_hz: float
    max_instruction_bytes: int

    @property
    def horizon(self) -> int: ...

    @property
    def reads_last_action(self) -> bool: ...

    @property
    def effective_window(self) -> int: ...

    @property
    def context_name(self) -> str: ...


class ServedLimits(Protocol):
    """The session store's caps (``SessionStore`` has these attributes)."""

    max_sessions: int
    ttl_s: float
    max_age_s: float

    def __len__(self) -> int: ...


@dataclass(frozen=True)
class ServedShapes:
    """Shapes a request must have and which requests carry touch."""

    cameras: dict[str, tuple[int, ...]]
    proprio: tuple[int, ...]
    tactile: tuple[int, ...]
    tactile_on_start: bool
    tactile_on_push: bool


def describe_server(
    model: ServedModel,
    shapes: ServedShapes,
    store: ServedLimits,
    model_id: str,
    device: str,
    max_message_bytes: int,
    encodings: tuple[str, ...],
    replica_id: str = "",
) -> ServerInfo:
    """The handshake reply of a server: the one place a :class:`ServerInfo` is assembled."""
    return ServerInfo(
        protocol_version=PROTOCOL_VERSION,
        model_id=model_id,
        mode=model.mode,
        horizon=model.horizon,
        num_blocks=model.num_blocks,
        block_size=model.block_size,
        steps_per_block=model.steps_per_block,
        action_dim=model.action_dim,
        control_hz=model.control_hz,
        cameras=dict(shapes.cameras),
        proprio_shape=shapes.proprio,
        tactile_shape=shapes.tactile,
        tactile_on_start=shapes.tactile_on_start,
        tactile_on_push=shapes.tactile_on_push,
        image_encodings=encodings,
        max_message_bytes=max_message_bytes,
        max_sessions=store.max_sessions,
        session_ttl_s=store.ttl_s,
        max_session_age_s=store.max_age_s,
        max_instruction_bytes=model.max_instruction_bytes,
        device=device,
        active_sessions=len(store),
        schedule_window=model.effective_window,
        context_encoder=model.context_name,
        replica_id=replica_id,
        reads_last_action=model.reads_last_action,
    )


@dataclass(frozen=True)
class Timing:
    """Where the server spent the reply's time, microseconds (``total_us`` excludes the transport)."""

    queue_us: int = 0
    compute_us: int = 0
    total_us: int = 0
    batch_size: int = 0


@dataclass(frozen=True)
class Block:
    """One block of B actions: ``actions`` float32 (B, d_a) in robot units, ``block_index`` 1..K.

    ``flow_times``: λ of the chunk's unfinished blocks ``block_index + 1 … K`` after this reply, as
    the server's schedule left them (empty after the last block).
    """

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
    flow_times: tuple[float, ...] = ()
    rtt_s: float = 0.0  # measured by the client: request sent -> reply decoded (never on the wire)

    def as_replay(self) -> Block:
        return replace(self, replayed=True)


@dataclass(frozen=True)
class GetServerInfo:
    pass


@dataclass(frozen=True)
class StartChunk:
    """Start a chunk: ``images`` per camera, uint8 (h, w, 3) arrays or still-encoded :class:`Jpeg`."""

    session_id: str  # "" opens a new session
    sequence: int
    images: dict[str, np.ndarray | Jpeg]
    proprio: np.ndarray | None
    instruction: str
    tactile: np.ndarray | None
    seed: int | None = None
    # Names an opening (empty session_id): a retry with the same id gets the same session, and with
    # the same sequence the same block, instead of a second session (at most 64 bytes).
    request_id: str = ""
    # The id the opened session shall have (client-chosen, so a proxy can route the opening by it);
    # "" = the server draws one. Ignored when session_id is set.
    open_session_id: str = ""
    # The target the robot commands now, float32 (action_dim,): a model that reads it
    # (ServerInfo.reads_last_action) starts the chunk from it. None = the last action the session was
    # sent (none on its first chunk).
    last_action: np.ndarray | None = None

    @property
    def routing_id(self) -> str:
        """The session this request concerns: its session_id, or the id an opening asks for."""
        return self.session_id or self.open_session_id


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
class EndSessionReply:
    session_id: str
    freed_bytes: int


Request = GetServerInfo | StartChunk | PushTactile | EndSession
Reply = ServerInfo | Block | EndSessionReply


# ---------------------------------------------------------------- the wire's layout of these fields
# Both codecs derive their field lists from the dataclasses above; only where the wire lays a field
# out otherwise (protos/tacforcing/v1/policy.proto, protos/ZMQ_SPEC.md: the same layout) is it named here.
INFO_LIMITS = (
    "max_message_bytes",
    "max_sessions",
    "session_ttl_s",
    "max_session_age_s",
    "max_instruction_bytes",
)
INFO_TENSOR_SPECS = {
    "proprio_shape": "proprio",
    "tactile_shape": "tactile",
}  # float32 TensorSpecs on the wire
CLIENT_ONLY = frozenset({"rtt_s"})  # measured by the client, never on the wire


def field_names(cls: type, leave_out: frozenset[str] | set[str] = frozenset()) -> tuple[str, ...]:
    """The dataclass's field names in their order, without ``leave_out``."""
    return tuple(f.name for f in fields(cls) if f.name not in leave_out)


# A Block's scalar fields (the wire holds them under their own names), and the Block made from their
# values positionally (a decoder's hot path: keyword arguments cost more than the decoding).
BLOCK_SCALARS = field_names(Block, {"actions", "timing", "flow_times", *CLIENT_ONLY})
_ACTIONS_AT = field_names(Block).index("actions")
assert field_names(Block, CLIENT_ONLY) == (
    *BLOCK_SCALARS[:_ACTIONS_AT],
    "actions",
    *BLOCK_SCALARS[_ACTIONS_AT:],
    "timing",
    "flow_times",
), "block_of assumes this field order"


def block_of(scalars: tuple, actions: np.ndarray, timing: Timing, flow_times: tuple[float, ...]) -> Block:
    """The Block of ``scalars`` (values of :data:`BLOCK_SCALARS`, in that order) and the rest."""
    return Block(*scalars[:_ACTIONS_AT], actions, *scalars[_ACTIONS_AT:], timing, flow_times)
