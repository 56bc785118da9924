"""The ZeroMQ adapter: a ROUTER socket speaking msgpack (protos/ZMQ_SPEC.md) over the same core.

One I/O thread owns the ROUTER socket (ZeroMQ sockets are not thread-safe). Pings and server info
are answered inline; model requests go to a worker pool, where a worker runs the model call itself
when it leads the batcher (or waits in it as a follower), and their replies come back to the I/O
thread over an inproc PUSH/PULL pair: two thread hand-offs per request.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import zmq

from tacforcing.client.protocol import msgpack_codec
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.msgpack_codec import error_map
from tacforcing.client.protocol.msgpack_ndarray import CodecError, OversizeError, peek_head, unpack_lenient
from tacforcing.server.serving.auth import ANONYMOUS, TokenTable, tokens
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.options import ZmqOptions

log = logging.getLogger(__name__)
_ids = itertools.count()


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
        self.sock = self._router()
        self._inbox = f"inproc://tacforcing-zmq-{next(_ids)}"
        self._results = self.ctx.socket(zmq.PULL)
        self._results.bind(self._inbox)
        self._local = threading.local()
        self._pushers: list[zmq.Socket] = []
        self._pushers_lock = threading.Lock()
        self._pool = ThreadPoolExecutor(opt.max_workers, thread_name_prefix="zmq-worker")
        self._pending = 0
        self._pending_lock = threading.Lock()
        self._closing = threading.Event()
        self._abort = threading.Event()  # grace is over: leave even with requests in flight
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

    # ---------------------------------------------------------------- I/O thread
    def _loop(self) -> None:
        poller = zmq.Poller()
        poller.register(self.sock, zmq.POLLIN)
        poller.register(self._results, zmq.POLLIN)
        while not self._abort.is_set():
            if self._closing.is_set() and self._idle():
                return
            events = dict(poller.poll(50))
            if self._results in events:
                while self._results.poll(0):
                    self.sock.send_multipart(self._results.recv_multipart(), copy=False)
            if self.sock in events:
                # While stopping, every request still gets a reply (UNAVAILABLE), never silence.
                self._receive(self.sock.recv_multipart(copy=False))

    def _idle(self) -> bool:
        with self._pending_lock:
            return self._pending == 0 and not self._results.poll(0)

    def _receive(self, frames: list[zmq.Frame]) -> None:
        envelope, last = [f.bytes for f in frames[:-1]], frames[-1]
        head, msg = _decode(last.bytes, self.opt.max_message_bytes)
        if isinstance(msg, PolicyError):
            self.core.refused("zmq", msg.code)
            self._send(envelope, {**head, **error_map(msg.code, msg.message)})
            return
        if self._closing.is_set() and msg["op"] != "ping":
            self._send(envelope, {**head, **error_map(Code.UNAVAILABLE, "server is stopping")})
            return
        principal = self._principal(msg, last)
        if isinstance(principal, PolicyError) or msg["op"] in ("ping", "get_server_info"):
            self._send(envelope, self._answer(msg, head, principal))  # cheap: answer on this thread
            return
        with self._pending_lock:
            self._pending += 1
        self._pool.submit(self._work, envelope, msg, head, principal, _deadline(msg))

    def _principal(self, msg: dict, frame: zmq.Frame) -> str | PolicyError:
        """The caller: its token's principal, else its CURVE public key (Z85), else anonymous."""
        if self.tokens:
            found = self.tokens.principal(msg.get("token"))
            return PolicyError(Code.UNAUTHENTICATED, "missing or wrong 'token'") if found is None else found
        if self._auth is not None:
            return frame.get("User-Id") or ANONYMOUS
        return ANONYMOUS

    def _send(self, envelope: list[bytes], reply: dict) -> None:
        self.sock.send_multipart([*envelope, msgpack_codec.packb(reply)])

    # ---------------------------------------------------------------- workers
    def _work(
        self, envelope: list[bytes], msg: dict, head: dict, principal: str, deadline: float | None
    ) -> None:
        try:
            frames = [*envelope, msgpack_codec.packb(self._answer(msg, head, principal, deadline))]
            self._pusher().send_multipart(frames)
        finally:
            with self._pending_lock:
                self._pending -= 1

    def _pusher(self) -> zmq.Socket:
        sock = getattr(self._local, "sock", None)
        if sock is None:
            sock = self._local.sock = self.ctx.socket(zmq.PUSH)
            sock.connect(self._inbox)
            with self._pushers_lock:
                self._pushers.append(sock)
        return sock

    def _answer(
        self, msg: dict, head: dict, principal: str | PolicyError, deadline: float | None = None
    ) -> dict:
        op = msg["op"]
        head = {"op": op, "id": msg.get("id"), **head}
        try:
            if op == "ping":
                return {**head, "ok": True, "op": "pong"}
            try:  # refusals before the core are counted here; the core counts its own
                if isinstance(principal, PolicyError):
                    raise principal
                request = msgpack_codec.request_from_map(op, msg)
            except PolicyError as exc:
                self.core.refused("zmq", exc.code)
                raise
            context = CallContext(deadline, "zmq", principal)
            reply = msgpack_codec.reply_to_map(self.core.handle(request, context))
            head["ok"] = True
            head.update(reply)
            return head
        except PolicyError as exc:
            return {**head, **error_map(exc.code, exc.message)}
        except Exception:
            log.exception("internal error in zmq %s", op)
            return {**head, **error_map(Code.INTERNAL, "internal server error")}

    # ---------------------------------------------------------------- shutdown
    def describe(self) -> str:
        return f"ZeroMQ listening on {self.address}" + (" (CURVE)" if self.opt.curve_secret_key else "")

    def set_serving(self, serving: bool) -> None:
        """No health service on ZeroMQ: while draining the core refuses new sessions itself."""

    def stop(self, grace_s: float = 5.0) -> None:
        """Stop reading requests, deliver the replies of in-flight ones (up to ``grace_s``), close."""
        self._closing.set()
        self._thread.join(timeout=grace_s)
        self._abort.set()
        self._thread.join()
        self._pool.shutdown(wait=True, cancel_futures=True)
        with self._pushers_lock:
            for sock in self._pushers:
                sock.close(linger=0)
        self._results.close(linger=0)
        self.sock.close(linger=0)
        if self._auth is not None:
            self._auth.stop()
        if self._owns_ctx:  # now, not in the garbage collector, where term() can block forever
            self.ctx.destroy(linger=0)
