"""tacforcing.v1 protobuf messages <-> core messages (used by the gRPC adapter)."""

from __future__ import annotations

import numpy as np

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.tensors import TensorError, dtype_code, from_proto, to_proto
from tacforcing.server.serving.errors import invalid
from tacforcing.server.serving.messages import (
    BlockReply,
    EndSession,
    EndSessionReply,
    PushTactile,
    ServerInfo,
    StartChunk,
)

_ENCODINGS = {"raw": pb.ENCODING_RAW, "jpeg": pb.ENCODING_JPEG}


def _tensor(msg: pb.Tensor, name: str, present: bool) -> object:
    if not present:
        return None
    try:
        return from_proto(msg)
    except TensorError as exc:
        raise invalid(f"{name}: {exc}") from None


def start_from_proto(msg: pb.StartChunkRequest) -> StartChunk:
    return StartChunk(
        session_id=msg.session_id, sequence=msg.sequence,
        images={name: _tensor(t, f"images[{name!r}]", True) for name, t in msg.images.items()},
        proprio=_tensor(msg.proprio, "proprio", msg.HasField("proprio")),
        instruction=msg.instruction,
        tactile=_tensor(msg.tactile, "tactile", msg.HasField("tactile")),
        seed=msg.seed if msg.HasField("seed") else None,
    )


def push_from_proto(msg: pb.PushTactileRequest) -> PushTactile:
    return PushTactile(msg.session_id, msg.sequence, msg.chunk_id,
                       _tensor(msg.tactile, "tactile", msg.HasField("tactile")))


def end_from_proto(msg: pb.EndSessionRequest) -> EndSession:
    return EndSession(msg.session_id)


def block_to_proto(reply: BlockReply) -> pb.BlockReply:
    t = reply.timing
    out = pb.BlockReply(
        session_id=reply.session_id, sequence=reply.sequence, chunk_id=reply.chunk_id,
        block_index=reply.block_index, first_step=reply.first_step, last_block=reply.last_block,
        seed=reply.seed, replayed=reply.replayed,
        timing=pb.Timing(queue_us=t.queue_us, compute_us=t.compute_us, total_us=t.total_us,
                         batch_size=t.batch_size),
    )
    to_proto(np.asarray(reply.actions, np.float32), out.actions)
    return out


def end_to_proto(reply: EndSessionReply) -> pb.EndSessionReply:
    return pb.EndSessionReply(session_id=reply.session_id, freed_bytes=reply.freed_bytes)


def _spec(dtype: str, shape: tuple[int, ...]) -> pb.TensorSpec:
    return pb.TensorSpec(dtype=dtype_code(dtype), shape=list(shape))


def info_to_proto(info: ServerInfo) -> pb.ServerInfo:
    return pb.ServerInfo(
        protocol_version=info.protocol_version, model_id=info.model_id, mode=info.mode,
        horizon=info.horizon, num_blocks=info.num_blocks, block_size=info.block_size,
        steps_per_block=info.steps_per_block, action_dim=info.action_dim, control_hz=info.control_hz,
        cameras=[pb.CameraSpec(name=n, image=_spec("uint8", s)) for n, s in info.cameras.items()],
        proprio=_spec("float32", info.proprio_shape), tactile=_spec("float32", info.tactile_shape),
        tactile_on_start=info.tactile_on_start, tactile_on_push=info.tactile_on_push,
        image_encodings=[_ENCODINGS[e] for e in info.image_encodings],
        limits=pb.Limits(max_message_bytes=info.max_message_bytes, max_sessions=info.max_sessions,
                         session_ttl_s=info.session_ttl_s, max_session_age_s=info.max_session_age_s,
                         max_instruction_bytes=info.max_instruction_bytes),
        device=info.device, active_sessions=info.active_sessions, schedule_window=info.schedule_window,
    )
