"""gRPC transport: ``tacforcing.v1.PolicyService`` over one channel, optional bearer token and TLS.

StartChunk and PushTactile go over one bidirectional ``Stream`` call by default (opened on first
use, reopened after it breaks); a server without that method (UNIMPLEMENTED) is then spoken to with
the unary methods for the rest of the transport's life. GetServerInfo and EndSession are unary.

Every call that concerns a session carries its id as the ``x-session-id`` metadata (an opening: the
``open_session_id`` it asks for), so a proxy can route it to the replica that holds the session. A
proxy routes a whole HTTP/2 stream by its opening headers, so a ``Stream`` call serves one session:
a request of another session (a new session after the old one was lost) opens a new ``Stream``.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import grpc
import numpy as np

from tacforcing.client.api import Block, PolicyError, ServerInfo, StartRequest
from tacforcing.client.grpc_stream import StreamCall
from tacforcing.client.protocol import MAX_MESSAGE_BYTES, stream_codec
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
from tacforcing.client.protocol import proto_codec as codec
from tacforcing.client.protocol.errors import Code
from tacforcing.client.protocol.messages import EndSession, PushTactile, StartChunk
from tacforcing.client.protocol.routing import routing_id, session_header

T = TypeVar("T")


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


def _status(exc: grpc.RpcError) -> grpc.StatusCode | None:
    return exc.code() if hasattr(exc, "code") else None


WRONG_PROTOCOL = "Failed parsing HTTP/2"
NOT_GRPC = (
    "this port does not speak gRPC (the server's ZeroMQ port?): use --transport zmq with it, "
    "or the server's gRPC port (--grpc-port, default 50051)"
)


HTTP1 = (
    "this port answers HTTP/1.1, not gRPC (the server's openpi websocket port, --openpi-port?): "
    "drive it with openpi-client, or use the server's gRPC port (--grpc-port, default 50051)"
)


def speaks_http1(address: str, timeout_s: float = 1.0) -> bool:
    """Whether ``host:port`` answers a plain HTTP/1.1 request (a websocket or web server): gRPC
    only sees such a peer close the socket, which reads like a server going down."""
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s) as sock:
            sock.sendall(b"GET / HTTP/1.1\r\nHost: probe\r\nConnection: close\r\n\r\n")
            return sock.recv(16).startswith(b"HTTP/1.")
    except (OSError, ValueError):
        return False


def _rpc_error(exc: grpc.RpcError) -> PolicyError:
    code = _status(exc)
    if code is None:
        return PolicyError(Code.INTERNAL, str(exc))
    known, detail = Code.parse(code.name), exc.details() or ""  # type: ignore[attr-defined]
    if WRONG_PROTOCOL in detail:  # the peer answered, but not in HTTP/2: not a gRPC port
        return PolicyError(Code.INCOMPATIBLE, NOT_GRPC)
    return PolicyError(known, detail if known.value == code.name else f"{code.name}: {detail}")


def _decoded(decode: Callable[[Any], T], reply: object) -> T:
    try:
        return decode(reply)
    except PolicyError as exc:  # the server sent something this client cannot use
        raise PolicyError(Code.INTERNAL, f"reply: {exc.message}") from None


class GrpcTransport:
    """A :class:`~tacforcing.client.api.PolicyTransport` over gRPC (``address`` = ``host:port``);
    ``stream=False`` uses the unary methods only."""

    def __init__(
        self,
        address: str,
        security: GrpcSecurity | None = None,
        max_message_bytes: int = MAX_MESSAGE_BYTES,
        stream: bool = True,
    ) -> None:
        self.address = address
        sec = security or GrpcSecurity()
        self._channel = _channel(address, sec, max_message_bytes)
        self._stub = pb_grpc.PolicyServiceStub(self._channel)
        self._metadata = (("authorization", f"Bearer {sec.token}"),) if sec.token else ()
        self.use_stream = stream  # turned off for good when the server lacks the method
        self._stream: StreamCall | None = None

    def _call(
        self, method: str, request: object, timeout_s: float, decode: Callable[[Any], T], session_id: str = ""
    ) -> T:
        metadata = self._metadata + session_header(session_id)
        try:
            reply = getattr(self._stub, method)(request, timeout=timeout_s, metadata=metadata or None)
        except grpc.RpcError as exc:
            raise _rpc_error(exc) from None
        return _decoded(decode, reply)

    def _block(self, request: StartChunk | PushTactile, timeout_s: float) -> Block:
        session = routing_id(request)
        if not self.use_stream:
            if isinstance(request, StartChunk):
                msg = codec.start_to_proto(request)
                return self._call("StartChunk", msg, timeout_s, codec.block_from_proto, session)
            msg = codec.push_to_proto(request)
            return self._call("PushTactile", msg, timeout_s, codec.block_from_proto, session)
        if self._stream is not None and self._stream.session_id != session:
            self._drop_stream()  # a proxy routed that stream by its opening header: not this session's
        stream = self._stream or StreamCall(self._stub, self._metadata, session)
        self._stream = stream
        try:
            reply = stream.ask(stream_codec.request_to_proto(request, timeout_s), timeout_s)
        except grpc.RpcError as exc:
            self._drop_stream()
            if _status(exc) == grpc.StatusCode.UNIMPLEMENTED:  # a server without Stream: unary from now on
                self.use_stream = False
                return self._block(request, timeout_s)
            if stream.timed_out:
                raise PolicyError(
                    Code.DEADLINE_EXCEEDED, "no reply on the stream before the deadline"
                ) from None
            if _status(exc) in (grpc.StatusCode.INTERNAL, grpc.StatusCode.UNKNOWN):
                # Our server answers every stream request in-band, errors too: a stream that ends
                # with a status was cut on the way (RST_STREAM: a proxy whose upstream died). The
                # link, not the server: retry it like any UNAVAILABLE.
                raise PolicyError(Code.UNAVAILABLE, f"the stream was cut: {exc.details()}") from None
            raise _rpc_error(exc) from None
        except StopIteration:
            self._drop_stream()
            raise PolicyError(Code.UNAVAILABLE, "the server closed the stream") from None
        outcome = _decoded(stream_codec.reply_from_proto, reply)
        if isinstance(outcome, PolicyError):  # the server's in-band answer: as the unary call's
            raise outcome
        return outcome

    def _drop_stream(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def server_info(self, timeout_s: float) -> ServerInfo:
        try:
            return self._call("GetServerInfo", pb.GetServerInfoRequest(), timeout_s, codec.info_from_proto)
        except PolicyError as exc:  # the first call of a session: tell a wrong port from a dead one
            # grpc says "Socket closed", "Connection reset" or "http1.x server" as it likes
            if exc.code == Code.UNAVAILABLE and speaks_http1(self.address):
                raise PolicyError(Code.INCOMPATIBLE, HTTP1) from None
            raise

    def start_chunk(self, request: StartRequest, timeout_s: float) -> Block:
        return self._block(request, timeout_s)

    def push_tactile(
        self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None, timeout_s: float
    ) -> Block:
        return self._block(PushTactile(session_id, sequence, chunk_id, tactile), timeout_s)

    def end_session(self, session_id: str, timeout_s: float) -> int:
        msg = codec.end_to_proto(EndSession(session_id))
        return self._call("EndSession", msg, timeout_s, codec.end_reply_from_proto, session_id).freed_bytes

    def close(self) -> None:
        self._drop_stream()
        self._channel.close()
