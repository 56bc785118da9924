"""The ZeroMQ adapter: a ROUTER socket speaking msgpack (protos/ZMQ_SPEC.md) over the same core.

One thread owns the ROUTER socket (ZeroMQ sockets are not thread-safe) and serves everything on
it without a thread hand-off: it reads every request waiting (up to the batcher's ``max_batch``),
answers pings, server info and refusals at once, gives the starts and pushes to
``PolicyCore.handle_many`` (their model work in shared calls, with any gRPC requests pending, this
thread leading or following in the batcher) and sends each reply as soon as its model call ends.
Requests that arrive during a model call wait in libzmq and are read, together, when it ends: the
next call's batch.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import zmq

from tacforcing.client.protocol import msgpack_codec
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Request
from tacforcing.client.protocol.msgpack_codec import error_map
from tacforcing.client.protocol.msgpack_ndarray import CodecError, OversizeError, peek_head, unpack_lenient
from tacforcing.server.serving.auth import ANONYMOUS, TokenTable, tokens
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.options import ZmqOptions

log = logging.getLogger(__name__)


def _deadline(msg: dict) -> float | None:
    """A request's optional ``timeout_ms`` as a monotonic deadline, counted from its arrival."""
    ms = msgpack_codec.timeout_ms(msg)
    return None if ms is None else time.monotonic() + ms / 1000


def _decode(payload: bytes, max_bytes: int) -> tuple[dict, dict | PolicyError]:
    """(reply head, request map) of a frame, or (head, the refusal): every refusal of a frame that
    names an ``op``/``id`` echoes them. The code comes from the error's type, never its text."""
    try:
        msg = unpack_lenient(payload, max_bytes)
    except OversizeError as exc:
        return msgpack_codec.reply_head(peek_head(payload)), PolicyError(Code.RESOURCE_EXHAUSTED, str(exc))
    except CodecError as exc:
        return {}, PolicyError(Code.INVALID_ARGUMENT, str(exc))
    head = msgpack_codec.reply_head(msg)
    try:
        msgpack_codec.check_request(msg)
    except PolicyError as exc:
        return head, exc
    return head, msg


class ZmqServer:
    def __init__(self, core: PolicyCore, opt: ZmqOptions, context: zmq.Context | None = None) -> None:
        self.core, self.opt = core, opt
        self.tokens = TokenTable(tokens(opt.token) + opt.tokens)
        self.authenticates = bool(self.tokens) or opt.curve_secret_key is not None
        self._owns_ctx = context is None
        self.ctx = context or zmq.Context()
        self._auth = self._setup_curve()
        # Frames as bytes; zmq.Frame objects only where CURVE's User-Id names the caller.
        self._copy = self._auth is None
        self.sock = self._router()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="zmq-io", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- setup
    def _router(self) -> zmq.Socket:
        opt, sock = self.opt, self.ctx.socket(zmq.ROUTER)
        ivl = int(opt.heartbeat_s * 1000)
        sock.setsockopt(zmq.HEARTBEAT_IVL, ivl)  # ZMTP pings: dead peers are dropped
        sock.setsockopt(zmq.HEARTBEAT_TIMEOUT, 3 * ivl)
        sock.setsockopt(zmq.HEARTBEAT_TTL, 3 * ivl)
        # Hard cap in libzmq (the peer is disconnected); the soft cap below answers with an error.
        sock.setsockopt(zmq.MAXMSGSIZE, 4 * opt.max_message_bytes + 65536)
        sock.setsockopt(zmq.LINGER, 0)
        if self._auth is not None:
            public, secret = zmq.auth.load_certificate(str(opt.curve_secret_key))
            sock.curve_secretkey, sock.curve_publickey, sock.curve_server = secret, public, True
        sock.bind(f"tcp://{opt.host}:{opt.port}")
        endpoint = sock.getsockopt_string(zmq.LAST_ENDPOINT)
        self.port = int(endpoint.rsplit(":", 1)[1])
        self.address = f"tcp://{opt.host}:{self.port}"
        return sock

    def _setup_curve(self) -> Any:
        if self.opt.curve_secret_key is None:
            return None
        if self.opt.curve_clients_dir is None:
            raise ValueError("CURVE needs an allow-list of client keys (--zmq-curve-clients DIR)")
        from zmq.auth.thread import ThreadAuthenticator

        auth = ThreadAuthenticator(self.ctx)
        auth.start()
        auth.configure_curve(domain="*", location=str(self.opt.curve_clients_dir))
        return auth

    # ---------------------------------------------------------------- the serving thread
    def _loop(self) -> None:
        # A blocking receive that times out (to see _closing) wakes faster than a poll, and a
        # request that is already waiting costs no poll at all.
        self.sock.setsockopt(zmq.RCVTIMEO, 50)
        while not self._closing.is_set():
            try:
                first = self.sock.recv_multipart(copy=self._copy)
            except zmq.Again:
                continue
            self._serve(self._read_waiting([first]))
        # Stopping: whatever already came gets an answer (UNAVAILABLE), never silence.
        while waiting := self._read_waiting([]):
            self._serve(waiting)

    def _read_waiting(self, waiting: list[list]) -> list[list]:
        """``waiting`` and the requests waiting on the socket after it, at most one model batch."""
        # ZMQ_EVENTS says whether a message waits: cheaper than a receive that raises zmq.Again.
        while len(waiting) < self.core.batcher.max_batch and self.sock.get(zmq.EVENTS) & zmq.POLLIN:
            waiting.append(self.sock.recv_multipart(zmq.NOBLOCK, copy=self._copy))
        return waiting

    def _serve(self, requests: list[list]) -> None:
        calls = [call for frames in requests if (call := self._receive(frames)) is not None]
        if calls:  # each reply goes out the moment it is ready, not after the whole batch

            def send(i: int, outcome: object) -> None:
                envelope, head, _, _ = calls[i]
                self._send(envelope, self._reply(head, outcome))

            self.core.handle_many([(request, ctx) for _, _, request, ctx in calls], on_reply=send)

    def _receive(self, frames: list) -> tuple[list[bytes], dict, Request, CallContext] | None:
        """A start, push or end for the core; anything else is answered here (None). ``frames``:
        bytes, or zmq.Frame objects under CURVE (whose ``User-Id`` names the caller)."""
        if self._copy:
            envelope, last, payload = frames[:-1], None, frames[-1]
        else:
            envelope, last = [f.bytes for f in frames[:-1]], frames[-1]
            payload = last.bytes
        head, msg = _decode(payload, self.opt.max_message_bytes)
        if isinstance(msg, PolicyError):
            self.core.refused("zmq", msg.code)
            self._send(envelope, {**head, **error_map(msg.code, msg.message)})
            return None
        op, head = msg["op"], {"op": msg["op"], "id": msg.get("id"), **head}
        if self._closing.is_set() and op != "ping":
            self._send(envelope, {**head, **error_map(Code.UNAVAILABLE, "server is stopping")})
            return None
        if op == "ping":
            self._send(envelope, {**head, "ok": True, "op": "pong"})
            return None
        try:  # refusals before the core are counted here; the core counts its own
            principal = self._principal(msg, last)
            if isinstance(principal, PolicyError):
                raise principal
            request = msgpack_codec.request_from_map(op, msg)
        except PolicyError as exc:
            self.core.refused("zmq", exc.code)
            self._send(envelope, {**head, **error_map(exc.code, exc.message)})
            return None
        return envelope, head, request, CallContext(_deadline(msg), "zmq", principal)

    @staticmethod
    def _reply(head: dict, outcome: object) -> dict:
        if isinstance(outcome, PolicyError):
            return {**head, **error_map(outcome.code, outcome.message)}
        try:
            return {**head, "ok": True, **msgpack_codec.reply_to_map(outcome)}  # type: ignore[arg-type]
        except Exception:
            log.exception("internal error encoding a zmq %s reply", head.get("op"))
            return {**head, **error_map(Code.INTERNAL, "internal server error")}

    def _principal(self, msg: dict, frame: zmq.Frame | None) -> str | PolicyError:
        """The caller: its token's principal, else its CURVE public key (Z85), else anonymous."""
        if self.tokens:
            found = self.tokens.principal(msg.get("token"))
            return PolicyError(Code.UNAUTHENTICATED, "missing or wrong 'token'") if found is None else found
        if self._auth is not None and frame is not None:
            return frame.get("User-Id") or ANONYMOUS
        return ANONYMOUS

    def _send(self, envelope: list[bytes], reply: dict) -> None:
        self.sock.send_multipart([*envelope, msgpack_codec.packb(reply)])

    # ---------------------------------------------------------------- shutdown
    def describe(self) -> str:
        return f"ZeroMQ listening on {self.address}" + (" (CURVE)" if self.opt.curve_secret_key else "")

    def set_serving(self, serving: bool) -> None:
        """No health service on ZeroMQ: while draining the core refuses new sessions itself."""

    def stop(self, grace_s: float = 5.0) -> None:
        """Finish the requests being served (up to ``grace_s``), answer the ones already waiting
        UNAVAILABLE, close."""
        self._closing.set()
        self._thread.join(timeout=grace_s)
        if self._thread.is_alive():  # a model call outlived the grace: its socket is closed after it
            log.warning("ZeroMQ listener still in a model call after %.1f s; waiting for it", grace_s)
            self._thread.join()
        self.sock.close(linger=0)
        if self._auth is not None:
            self._auth.stop()
        if self._owns_ctx:  # now, not in the garbage collector, where term() can block forever
            self.ctx.destroy(linger=0)
