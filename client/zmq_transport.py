"""ZeroMQ transport: a DEALER socket speaking msgpack maps (protos/ZMQ_SPEC.md), optional token and CURVE.

One request in flight; replies are matched by ``id`` (an error reply without one answers a frame
the server could not decode, i.e. the request in flight). After a timeout the socket is thrown away and
a fresh one connected (the "lazy pirate" pattern), so a late reply can never be read as the answer
to a later request.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import zmq

from tacforcing.client.api import Block, PolicyError, ServerInfo, StartRequest
from tacforcing.client.protocol import MAX_MESSAGE_BYTES
from tacforcing.client.protocol import msgpack_codec as codec
from tacforcing.client.protocol.errors import Code
from tacforcing.client.protocol.messages import EndSession, GetServerInfo, PushTactile, Request

T = TypeVar("T")


@dataclass(frozen=True)
class ZmqSecurity:
    """``token`` travels in each request; CURVE needs the server's public-key certificate file and
    this client's secret-key certificate file (``zmq.auth.create_certificates`` makes both)."""

    token: str | None = None
    curve_server_cert: Path | None = None
    curve_client_cert: Path | None = None


class ZmqTransport:
    """A :class:`~tacforcing.client.api.PolicyTransport` over ZeroMQ (``address`` = ``tcp://host:port``).

    ``context`` defaults to the process-wide ``zmq.Context.instance()``. A private context stays the
    caller's: close this transport, then ``destroy()`` the context; one left to the garbage collector
    can block forever in ``term()`` (pyzmq clears its weak socket list before the finalizer runs)."""

    def __init__(
        self,
        address: str,
        security: ZmqSecurity | None = None,
        max_message_bytes: int = MAX_MESSAGE_BYTES,
        context: zmq.Context | None = None,
    ) -> None:
        self.address = address if "://" in address else f"tcp://{address}"
        self._sec = security or ZmqSecurity()
        self._ctx = context or zmq.Context.instance()
        self._max_bytes = max_message_bytes
        self._ids = itertools.count(1)
        self._sock: zmq.Socket | None = None

    def _socket(self) -> zmq.Socket:
        if self._sock is None:
            sock = self._ctx.socket(zmq.DEALER)
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.RECONNECT_IVL, 50)
            sock.setsockopt(zmq.RECONNECT_IVL_MAX, 500)
            if self._sec.curve_server_cert is not None:
                from zmq.auth import load_certificate  # pyzmq's own loader, only needed with CURVE

                server_public, _ = load_certificate(str(self._sec.curve_server_cert))
                public, secret = load_certificate(str(self._sec.curve_client_cert))
                sock.curve_serverkey, sock.curve_publickey, sock.curve_secretkey = (
                    server_public,
                    public,
                    secret,
                )
            sock.connect(self.address)
            self._sock = sock
        return self._sock

    def _reset(self) -> None:
        if self._sock is not None:
            self._sock.close(linger=0)
            self._sock = None

    def request(self, op: str, timeout_s: float, **fields: Any) -> dict:
        """Send one request map and wait for its reply map (or raise :class:`PolicyError`)."""
        rid = next(self._ids)
        msg = {"op": op, "id": rid, "timeout_ms": max(1, int(timeout_s * 1000)), **fields}
        if self._sec.token:
            msg["token"] = self._sec.token
        sock, deadline = self._socket(), time.monotonic() + timeout_s
        sock.send(codec.packb(msg))
        while (left := deadline - time.monotonic()) > 0:
            sock.setsockopt(zmq.RCVTIMEO, int(left * 1000) + 1)  # a timed receive: no poll first
            try:
                data = sock.recv()
            except zmq.Again:
                break
            try:
                reply = codec.unpackb(data, max_bytes=4 * self._max_bytes)
            except codec.CodecError as exc:
                raise PolicyError(Code.INTERNAL, f"undecodable reply: {exc}") from None
            if not isinstance(reply, dict):
                continue
            if not reply.get("ok") and "id" not in reply:  # the server could not read our frame at all
                raise codec.error_from_map(reply)
            if reply.get("id") == rid:
                if not reply.get("ok"):
                    raise codec.error_from_map(reply)
                return reply
        self._reset()
        raise PolicyError(Code.DEADLINE_EXCEEDED, f"no reply from {self.address} within {timeout_s:.3g} s")

    def _call(self, request: Request, timeout_s: float, decode: Callable[[dict], T]) -> T:
        op, fields = codec.request_to_map(request)
        reply = self.request(op, timeout_s, **fields)
        try:
            return decode(reply)
        except PolicyError as exc:  # the server sent something this client cannot use
            raise PolicyError(Code.INTERNAL, f"reply: {exc.message}") from None

    def server_info(self, timeout_s: float) -> ServerInfo:
        try:
            return self._call(GetServerInfo(), timeout_s, codec.info_from_map)
        except PolicyError as exc:  # the handshake: silence is most often a wrong port or transport
            if exc.code is not Code.DEADLINE_EXCEEDED:
                raise
            raise PolicyError(
                exc.code,
                f"{exc.message}: is the server up, and is this its ZeroMQ port (--zmq-port, default "
                "5555)? A gRPC port never answers ZeroMQ: use --transport grpc there",
            ) from None

    def start_chunk(self, request: StartRequest, timeout_s: float) -> Block:
        return self._call(request, timeout_s, codec.block_from_map)

    def push_tactile(
        self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None, timeout_s: float
    ) -> Block:
        return self._call(
            PushTactile(session_id, sequence, chunk_id, tactile), timeout_s, codec.block_from_map
        )

    def end_session(self, session_id: str, timeout_s: float) -> int:
        return self._call(EndSession(session_id), timeout_s, codec.end_reply_from_map).freed_bytes

    def close(self) -> None:
        self._reset()
