"""tacforcing.v1 protobuf messages <-> :mod:`.messages`, both directions (the gRPC wire format).

Decoding a request raises ``PolicyError(INVALID_ARGUMENT)`` naming the field; a transport that
decodes a reply turns any error into INTERNAL (the server sent something this client cannot use).
"""

from __future__ import annotations

from operator import attrgetter

import numpy as np

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.errors import invalid
from tacforcing.client.protocol.messages import (
    BLOCK_SCALARS,
    INFO_LIMITS,
    INFO_TENSOR_SPECS,
    Block,
    EndSession,
    EndSessionReply,
    PushTactile,
    ServerInfo,
    StartChunk,
    Timing,
    block_of,
    field_names,
)
from tacforcing.client.protocol.tensors import (
    DTYPE_NAMES,
    Jpeg,
    TensorError,
    dtype_code,
    from_proto,
    jpeg_to_proto,
    to_proto,
)

_ENCODING_CODES = {"raw": pb.ENCODING_RAW, "jpeg": pb.ENCODING_JPEG}
_ENCODING_NAMES = {code: name for name, code in _ENCODING_CODES.items()}
# Fields the proto message holds under the dataclass's name, as scalars: copied one to one.
_INFO_PLAIN = field_names(ServerInfo, {"cameras", "image_encodings", *INFO_LIMITS, *INFO_TENSOR_SPECS})
_TIMING = field_names(Timing)
_block_values, _timing_values = attrgetter(*BLOCK_SCALARS), attrgetter(*_TIMING)


def _tensor(msg: pb.Tensor, name: str, present: bool = True) -> np.ndarray | Jpeg | None:
    if not present:
        return None
    try:
        return from_proto(msg)
    except TensorError as exc:
        raise invalid(f"{name}: {exc}") from None


def _put(value: np.ndarray | Jpeg, out: pb.Tensor) -> None:
    if isinstance(value, Jpeg):
        jpeg_to_proto(value.data, value.shape, out)
    else:
        to_proto(np.asarray(value), out)


# ---------------------------------------------------------------- requests
def start_to_proto(req: StartChunk, out: pb.StartChunkRequest | None = None) -> pb.StartChunkRequest:
    """The request, into ``out`` when given (an unset field of an enclosing message: filled in
    place, not built apart and copied in)."""
    msg = pb.StartChunkRequest() if out is None else out
    msg.SetInParent()  # present even when every field has its default
    msg.session_id, msg.sequence, msg.instruction = req.session_id, req.sequence, req.instruction
    msg.request_id, msg.open_session_id = req.request_id, req.open_session_id
    if req.seed is not None:
        msg.seed = req.seed
    for cam, image in req.images.items():
        _put(image, msg.images[cam])
    if req.proprio is not None:
        _put(req.proprio, msg.proprio)
    if req.tactile is not None:
        _put(req.tactile, msg.tactile)
    if req.last_action is not None:
        _put(req.last_action, msg.last_action)
    return msg


def start_from_proto(msg: pb.StartChunkRequest) -> StartChunk:
    return StartChunk(
        session_id=msg.session_id,
        sequence=msg.sequence,
        images={name: _tensor(t, f"images[{name!r}]") for name, t in msg.images.items()},
        proprio=_tensor(msg.proprio, "proprio", msg.HasField("proprio")),
        instruction=msg.instruction,
        tactile=_tensor(msg.tactile, "tactile", msg.HasField("tactile")),
        seed=msg.seed if msg.HasField("seed") else None,
        request_id=msg.request_id,
        open_session_id=msg.open_session_id,
        last_action=_tensor(msg.last_action, "last_action", msg.HasField("last_action")),
    )


def push_to_proto(req: PushTactile, out: pb.PushTactileRequest | None = None) -> pb.PushTactileRequest:
    """The request, into ``out`` when given (see :func:`start_to_proto`)."""
    msg = pb.PushTactileRequest() if out is None else out
    msg.SetInParent()
    msg.session_id, msg.sequence, msg.chunk_id = req.session_id, req.sequence, req.chunk_id
    if req.tactile is not None:
        _put(req.tactile, msg.tactile)
    return msg


def push_from_proto(msg: pb.PushTactileRequest) -> PushTactile:
    return PushTactile(
        msg.session_id, msg.sequence, msg.chunk_id, _tensor(msg.tactile, "tactile", msg.HasField("tactile"))
    )


def end_to_proto(req: EndSession) -> pb.EndSessionRequest:
    return pb.EndSessionRequest(session_id=req.session_id)


def end_from_proto(msg: pb.EndSessionRequest) -> EndSession:
    return EndSession(msg.session_id)


# ---------------------------------------------------------------- replies
def block_to_proto(block: Block, out: pb.BlockReply | None = None) -> pb.BlockReply:
    """The reply, into ``out`` when given (see :func:`start_to_proto`)."""
    msg = pb.BlockReply() if out is None else out
    msg.SetInParent()
    for name, value in zip(BLOCK_SCALARS, _block_values(block), strict=True):
        setattr(msg, name, value)
    msg.flow_times.extend(block.flow_times)
    timing = msg.timing
    timing.SetInParent()  # always sent, zeros included
    for name, value in zip(_TIMING, _timing_values(block.timing), strict=True):
        setattr(timing, name, value)
    to_proto(np.asarray(block.actions, np.float32), msg.actions)
    return msg


def block_from_proto(m: pb.BlockReply) -> Block:
    actions = _tensor(m.actions, "actions")
    if not isinstance(actions, np.ndarray):
        raise invalid("actions: not a RAW tensor")
    flow_times = tuple(m.flow_times[:])  # a slice copies in C (~4x cheaper than iterating the container)
    return block_of(_block_values(m), actions, Timing(*_timing_values(m.timing)), flow_times)


def end_reply_to_proto(reply: EndSessionReply) -> pb.EndSessionReply:
    return pb.EndSessionReply(session_id=reply.session_id, freed_bytes=reply.freed_bytes)


def end_reply_from_proto(m: pb.EndSessionReply) -> EndSessionReply:
    return EndSessionReply(m.session_id, int(m.freed_bytes))


def _spec(dtype: str, shape: tuple[int, ...]) -> pb.TensorSpec:
    return pb.TensorSpec(dtype=dtype_code(dtype), shape=list(shape))


def _shape(spec: pb.TensorSpec, dtype: str) -> tuple[int, ...]:
    if DTYPE_NAMES.get(spec.dtype) != dtype:
        raise invalid(f"server info: expected a {dtype} tensor spec, got dtype {spec.dtype}")
    return tuple(int(d) for d in spec.shape)


def info_to_proto(info: ServerInfo) -> pb.ServerInfo:
    return pb.ServerInfo(
        **{name: getattr(info, name) for name in _INFO_PLAIN},
        **{wire: _spec("float32", getattr(info, name)) for name, wire in INFO_TENSOR_SPECS.items()},
        cameras=[pb.CameraSpec(name=n, image=_spec("uint8", s)) for n, s in info.cameras.items()],
        image_encodings=[_ENCODING_CODES[e] for e in info.image_encodings],
        limits=pb.Limits(**{name: getattr(info, name) for name in INFO_LIMITS}),
    )


def info_from_proto(m: pb.ServerInfo) -> ServerInfo:
    return ServerInfo(
        **{name: getattr(m, name) for name in _INFO_PLAIN},
        **{name: _shape(getattr(m, wire), "float32") for name, wire in INFO_TENSOR_SPECS.items()},
        **{name: getattr(m.limits, name) for name in INFO_LIMITS},
        cameras={c.name: _shape(c.image, "uint8") for c in m.cameras},
        image_encodings=tuple(_ENCODING_NAMES.get(e, str(e)) for e in m.image_encodings),
    )
