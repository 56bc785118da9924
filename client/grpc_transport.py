"""gRPC transport: ``tacforcing.v1.PolicyService`` over one channel, optional bearer token and TLS."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import grpc
import numpy as np

from tacforcing.client.api import INTERNAL, Block, PolicyError, ServerInfo, StartRequest, Timing
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
from tacforcing.client.protocol.tensors import (
    DTYPE_NAMES,
    Jpeg,
    TensorError,
    from_proto,
    jpeg_to_proto,
    to_proto,
)

_ENCODINGS = {pb.ENCODING_RAW: "raw", pb.ENCODING_JPEG: "jpeg"}


@dataclass(frozen=True)
class GrpcSecurity:
    """Bearer token and TLS: ``tls_ca`` trusts the server; ``tls_cert``/``tls_key`` for mutual TLS."""

    token: str | None = None
    tls_ca: Path | None = None
    tls_cert: Path | None = None
    tls_key: Path | None = None
    tls: bool = False  # TLS with the system's roots (when no tls_ca is given)


def _channel(address: str, sec: GrpcSecurity, max_message_bytes: int) -> grpc.Channel:
    options = [
        ("grpc.max_receive_message_length", max_message_bytes),
        ("grpc.max_send_message_length", max_message_bytes),
        # Come back quickly after a server restart (gRPC's default first backoff is 1 s).
        ("grpc.initial_reconnect_backoff_ms", 50),
        ("grpc.min_reconnect_backoff_ms", 50),
        ("grpc.max_reconnect_backoff_ms", 500),
        ("grpc.keepalive_time_ms", 10_000),
    ]
    if not (sec.tls or sec.tls_ca or sec.tls_cert):
        return grpc.insecure_channel(address, options=options)
    read = lambda p: Path(p).read_bytes() if p else None  # noqa: E731
    creds = grpc.ssl_channel_credentials(read(sec.tls_ca), read(sec.tls_key), read(sec.tls_cert))
    return grpc.secure_channel(address, creds, options=options)


class GrpcTransport:
    """A :class:`~tacforcing.client.api.PolicyTransport` over gRPC (``address`` = ``host:port``)."""

    def __init__(self, address: str, security: GrpcSecurity | None = None, max_message_bytes: int = 4 << 20) -> None:
        self.address = address
        sec = security or GrpcSecurity()
        self._channel = _channel(address, sec, max_message_bytes)
        self._stub = pb_grpc.PolicyServiceStub(self._channel)
        self._metadata = (("authorization", f"Bearer {sec.token}"),) if sec.token else None

    def _call(self, method: str, request: object, timeout_s: float) -> object:
        try:
            return getattr(self._stub, method)(request, timeout=timeout_s, metadata=self._metadata)
        except grpc.RpcError as exc:
            code = exc.code() if hasattr(exc, "code") else None
            raise PolicyError(code.name if code else INTERNAL, (exc.details() or "") if code else str(exc)) from None

    def server_info(self, timeout_s: float) -> ServerInfo:
        return info_from_proto(self._call("GetServerInfo", pb.GetServerInfoRequest(), timeout_s))

    def start_chunk(self, request: StartRequest, timeout_s: float) -> Block:
        msg = pb.StartChunkRequest(session_id=request.session_id, sequence=request.sequence,
                                   instruction=request.instruction, seed=request.seed)
        for cam, image in request.images.items():
            if isinstance(image, Jpeg):
                jpeg_to_proto(image.data, image.shape, msg.images[cam])
            else:
                to_proto(image, msg.images[cam])
        to_proto(np.asarray(request.proprio, np.float32), msg.proprio)
        if request.tactile is not None:
            to_proto(np.asarray(request.tactile, np.float32), msg.tactile)
        return block_from_proto(self._call("StartChunk", msg, timeout_s))

    def push_tactile(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None,
                     timeout_s: float) -> Block:
        msg = pb.PushTactileRequest(session_id=session_id, sequence=sequence, chunk_id=chunk_id)
        if tactile is not None:
            to_proto(np.asarray(tactile, np.float32), msg.tactile)
        return block_from_proto(self._call("PushTactile", msg, timeout_s))

    def end_session(self, session_id: str, timeout_s: float) -> int:
        return int(self._call("EndSession", pb.EndSessionRequest(session_id=session_id), timeout_s).freed_bytes)

    def close(self) -> None:
        self._channel.close()


def _shape(spec: pb.TensorSpec, dtype: str) -> tuple[int, ...]:
    if DTYPE_NAMES.get(spec.dtype) != dtype:
        raise PolicyError(INTERNAL, f"server info: expected {dtype} tensor spec, got dtype {spec.dtype}")
    return tuple(int(d) for d in spec.shape)


def info_from_proto(m: pb.ServerInfo) -> ServerInfo:
    lim = m.limits
    return ServerInfo(
        protocol_version=m.protocol_version, model_id=m.model_id, mode=m.mode, horizon=m.horizon,
        num_blocks=m.num_blocks, block_size=m.block_size, steps_per_block=m.steps_per_block,
        action_dim=m.action_dim, control_hz=m.control_hz,
        cameras={c.name: _shape(c.image, "uint8") for c in m.cameras},
        proprio_shape=_shape(m.proprio, "float32"), tactile_shape=_shape(m.tactile, "float32"),
        tactile_on_start=m.tactile_on_start, tactile_on_push=m.tactile_on_push,
        image_encodings=tuple(_ENCODINGS.get(e, str(e)) for e in m.image_encodings),
        max_message_bytes=lim.max_message_bytes, max_sessions=lim.max_sessions,
        session_ttl_s=lim.session_ttl_s, max_session_age_s=lim.max_session_age_s,
        max_instruction_bytes=lim.max_instruction_bytes, device=m.device, active_sessions=m.active_sessions,
        schedule_window=m.schedule_window,
    )


def block_from_proto(m: pb.BlockReply) -> Block:
    try:
        actions = from_proto(m.actions)
    except TensorError as exc:
        raise PolicyError(INTERNAL, f"reply actions: {exc}") from None
    if not isinstance(actions, np.ndarray):
        raise PolicyError(INTERNAL, "reply actions: not a RAW tensor")
    t = m.timing
    return Block(m.session_id, m.sequence, m.chunk_id, m.block_index, m.first_step, actions, m.last_block,
                 m.seed, m.replayed, Timing(t.queue_us, t.compute_us, t.total_us, t.batch_size))

