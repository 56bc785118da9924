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
from tacforcing.server.serving.auth import token_ok
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.options import ZmqOptions

log = logging.getLogger(__name__)
_ids = itertools.count()


def _deadline(timeout_ms: object) -> float | None:
    """A request's optional ``timeout_ms`` as a monotonic deadline, counted from its arrival."""
    if isinstance(timeout_ms, int) and not isinstance(timeout_ms, bool) and timeout_ms > 0:
        return time.monotonic() + timeout_ms / 1000
    return None


class ZmqServer:
    def __init__(self, core: PolicyCore, opt: ZmqOptions, context: zmq.Context | None = None) -> None:
        self.core, self.opt = core, opt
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
        reading = True
        while not self._abort.is_set():
            if self._closing.is_set():
                if reading:
                    poller.unregister(self.sock)
                    reading = False
                if self._idle():
                    return
            events = dict(poller.poll(50))
            if self._results in events:
                while self._results.poll(0):
                    self.sock.send_multipart(self._results.recv_multipart(), copy=False)
            if self.sock in events:
                self._receive(self.sock.recv_multipart())

    def _idle(self) -> bool:
        with self._pending_lock:
            return self._pending == 0 and not self._results.poll(0)

    def _receive(self, frames: list[bytes]) -> None:
        envelope, payload = frames[:-1], frames[-1]
        try:
            msg = msgpack_codec.unpackb(payload, max_bytes=self.opt.max_message_bytes)
        except msgpack_codec.CodecError as exc:
            code = Code.RESOURCE_EXHAUSTED if "exceeds" in str(exc) else Code.INVALID_ARGUMENT
            self._send(envelope, error_map(code, str(exc)))
            return
        if not isinstance(msg, dict) or not isinstance(msg.get("op"), str):
            self._send(envelope, error_map(Code.INVALID_ARGUMENT, "a request is a map with a string 'op'"))
            return
        if msg["op"] in ("ping", "get_server_info"):  # cheap: answer on this thread
            self._send(envelope, self._answer(msg))
            return
        with self._pending_lock:
            self._pending += 1
        self._pool.submit(self._work, envelope, msg, _deadline(msg.get("timeout_ms")))

    def _send(self, envelope: list[bytes], reply: dict) -> None:
        self.sock.send_multipart([*envelope, msgpack_codec.packb(reply)])

    # ---------------------------------------------------------------- workers
    def _work(self, envelope: list[bytes], msg: dict, deadline: float | None) -> None:
        try:
            frames = [*envelope, msgpack_codec.packb(self._answer(msg, deadline))]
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

    def _answer(self, msg: dict, deadline: float | None = None) -> dict:
        op = msg["op"]
        head = {"op": op, "id": msg.get("id")}
        try:
            if op == "ping":
                return {**head, "ok": True, "op": "pong"}
            if self.opt.token and not token_ok(
                self.opt.token, msg.get("token") if isinstance(msg.get("token"), str) else None
            ):
                raise PolicyError(Code.UNAUTHENTICATED, "missing or wrong 'token'")
            request = msgpack_codec.request_from_map(op, msg)
            reply = msgpack_codec.reply_to_map(self.core.handle(request, CallContext(deadline, "zmq")))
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
