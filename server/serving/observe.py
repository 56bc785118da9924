"""What the core tells observers about each request it answers (metrics, session logs).

Light: no prometheus import; :class:`Observer` is the protocol, :data:`NO_OBSERVER` does nothing.
Observers run on the request's thread after the reply is built, so they must only count.
"""

from __future__ import annotations

import logging
from typing import Any, Protocol

from tacforcing.client.protocol.errors import Code
from tacforcing.client.protocol.messages import Block, EndSession, PushTactile, Reply, Request, StartChunk

log = logging.getLogger("tacforcing.serve.sessions")


class Observer(Protocol):
    def replied(self, transport: str, request: Request, reply: Reply) -> None: ...

    def failed(self, transport: str, request: Request | None, code: Code) -> None: ...  # None: undecoded


class _Nothing:
    def replied(self, transport: str, request: Request, reply: Reply) -> None:
        pass

    def failed(self, transport: str, request: Request | None, code: Code) -> None:
        pass


NO_OBSERVER: Observer = _Nothing()


def session_fields(request: Request | None, reply: Reply | None = None) -> dict[str, Any]:
    """``session``/``chunk``/``block`` of a request (and its reply), for a log record's ``extra``."""
    fields: dict[str, Any] = {}
    if isinstance(reply, Block):
        return {"session": reply.session_id, "chunk": reply.chunk_id, "block": reply.block_index}
    if isinstance(request, (StartChunk, PushTactile, EndSession)) and request.session_id:
        fields["session"] = request.session_id
    if isinstance(request, PushTactile):
        fields["chunk"] = request.chunk_id
    return fields


class SessionLog:
    """Debug lines per block and per refused request, with the session's fields (``--log-format json``)."""

    def replied(self, transport: str, request: Request, reply: Reply) -> None:
        if isinstance(reply, Block) and log.isEnabledFor(logging.DEBUG):
            log.debug(
                "%s block served over %s", _kind(request), transport, extra=session_fields(request, reply)
            )

    def failed(self, transport: str, request: Request | None, code: Code) -> None:
        if log.isEnabledFor(logging.DEBUG):
            log.debug(
                "%s refused over %s: %s", _kind(request), transport, code, extra=session_fields(request)
            )


def _kind(request: Request | None) -> str:
    return "an undecodable request" if request is None else type(request).__name__


class Observers:
    """Several observers as one."""

    def __init__(self, *observers: Observer) -> None:
        self.observers = observers

    def replied(self, transport: str, request: Request, reply: Reply) -> None:
        for o in self.observers:
            o.replied(transport, request, reply)

    def failed(self, transport: str, request: Request | None, code: Code) -> None:
        for o in self.observers:
            o.failed(transport, request, code)
