"""Per-call facts the transports hand the core, beside the wire messages of
:mod:`tacforcing.client.protocol.messages` (which the core takes and returns as they are)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CallContext:
    """Per-call facts from the transport: the caller's deadline (``time.monotonic()`` seconds) and
    the transport's name (a key of the client's ``TRANSPORTS``; it labels the metrics) and the
    caller's principal (:mod:`~tacforcing.server.serving.auth`; ``""`` when no auth is configured)."""

    deadline: float | None = None
    transport: str = ""
    principal: str = ""
