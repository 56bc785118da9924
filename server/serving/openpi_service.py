"""openpi's websocket protocol over the same core, so an unmodified ``openpi_client`` drives a session.

Wire format (openpi's ``WebsocketPolicyServer``): on connect the server sends one binary frame, the
metadata, here our server info as a map with the keys of ``get_server_info`` in protos/ZMQ_SPEC.md;
then each binary frame from the client is one ``infer(obs)`` (msgpack-numpy, decoded by
:mod:`tacforcing.client.protocol.openpi_numpy`, which refuses object arrays) and is answered by one
binary frame, the block (:mod:`.openpi_session`). A refused request is answered by one text frame,
``"<CODE>: <message>"`` (openpi's client raises it as a RuntimeError); the session is unchanged and
the connection stays open. One connection is one session, ended when the connection closes.
``GET /healthz`` answers 200, as openpi's server does. One thread per connection (the sync server).
"""

from __future__ import annotations

import contextlib
import http
import logging
import threading
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.server import Request, Response, ServerConnection, serve

from tacforcing.client.protocol import openpi_numpy
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Block, EndSession, GetServerInfo, PushTactile, StartChunk
from tacforcing.client.protocol.msgpack_codec import reply_to_map
from tacforcing.server.serving.auth import token_ok
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.openpi_session import OpenpiSession
from tacforcing.server.serving.options import OpenpiOptions

log = logging.getLogger(__name__)
TRANSPORT = "openpi"  # labels this listener's requests in metrics and logs


def presented_token(request: Request) -> str | None:
    """openpi's client sends ``Authorization: Api-Key T``; ``Bearer T`` is accepted as well."""
    value = request.headers.get("Authorization") or ""
    for scheme in ("Api-Key ", "Bearer "):
        if value.startswith(scheme):
            return value[len(scheme) :]
    return None


def _fields(session: OpenpiSession) -> dict[str, Any]:
    return {"session": session.session_id} if session.session_id else {}


class OpenpiServer:
    def __init__(self, core: PolicyCore, opt: OpenpiOptions) -> None:
        self.core, self.opt = core, opt
        self.authenticates = bool(opt.token)  # the API key; every connection is its own session
        self._connections: set[ServerConnection] = set()
        self._lock = threading.Lock()
        self._server = serve(
            self._handle,
            opt.host,
            opt.port,
            compression=None,  # as openpi's server: arrays do not compress, latency matters
            max_size=opt.max_message_bytes,  # a larger frame closes the connection (1009)
            close_timeout=2.0,  # at stop, an unresponsive robot holds the shutdown this long at most
            process_request=self._process_request,
        )
        self.port = int(self._server.socket.getsockname()[1])
        self.address = f"ws://{opt.host}:{self.port}"
        self._thread = threading.Thread(target=self._server.serve_forever, name="openpi-ws", daemon=True)
        self._thread.start()

    def _process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        if request.path == "/healthz":
            return connection.respond(http.HTTPStatus.OK, "OK\n")
        if self.opt.token and not token_ok(self.opt.token, presented_token(request)):
            return connection.respond(http.HTTPStatus.UNAUTHORIZED, "missing or wrong API key\n")
        return None

    # ---------------------------------------------------------------- one connection
    def _handle(self, ws: ServerConnection) -> None:
        with self._lock:
            self._connections.add(ws)
        session = OpenpiSession(self.core.config.max_instruction_bytes)
        try:
            ws.send(openpi_numpy.packb(reply_to_map(self.core.handle(GetServerInfo(), self._ctx()))))
            for frame in ws:
                ws.send(self._answer(session, frame))
        except ConnectionClosed:  # the robot went away (or the server is stopping)
            pass
        except Exception:
            log.exception("openpi connection failed")
        finally:
            with self._lock:
                self._connections.discard(ws)
            self._end(session)

    def _request(self, session: OpenpiSession, frame: bytes | str) -> StartChunk | PushTactile:
        if isinstance(frame, str):
            raise PolicyError(Code.INVALID_ARGUMENT, "send observations as binary msgpack frames")
        try:
            obs = openpi_numpy.unpackb(frame, self.opt.max_message_bytes)
        except openpi_numpy.CodecError as exc:
            raise PolicyError(Code.INVALID_ARGUMENT, str(exc)) from None
        return session.request(obs)

    def _answer(self, session: OpenpiSession, frame: bytes | str) -> bytes | str:
        try:
            try:
                request = self._request(session, frame)
            except PolicyError as exc:  # refused before the core: counted like the core's own
                self.core.refused(TRANSPORT, exc.code)
                raise
            reply = self.core.handle(request, self._ctx())
            if not isinstance(reply, Block):
                raise PolicyError(Code.INTERNAL, "the core answered an observation with no block")
            return openpi_numpy.packb(session.advance(reply))
        except PolicyError as exc:
            log.info("openpi request refused: %s: %s", exc.code.value, exc.message, extra=_fields(session))
            return f"{exc.code.value}: {exc.message}"
        except Exception:
            log.exception("internal error in an openpi request")
            return f"{Code.INTERNAL.value}: internal server error"

    def _end(self, session: OpenpiSession) -> None:
        if not session.session_id:
            return
        with contextlib.suppress(PolicyError):  # already evicted: nothing to free
            self.core.handle(EndSession(session.session_id), self._ctx())

    @staticmethod
    def _ctx() -> CallContext:
        return CallContext(None, TRANSPORT)

    # ---------------------------------------------------------------- listener protocol
    def describe(self) -> str:
        return f"openpi websocket listening on {self.address}" + (" (API key)" if self.opt.token else "")

    def set_serving(self, serving: bool) -> None:
        """No health states here: while draining the core refuses new sessions itself."""

    def stop(self, grace_s: float = 5.0) -> None:
        """Stop accepting, close open connections (their sessions end), wait for the handlers."""
        self._server.shutdown()
        self._thread.join(timeout=grace_s)
        with self._lock:
            open_now: list[Any] = list(self._connections)
        for ws in open_now:
            ws.close(code=1001, reason="server stopping")
