"""Per-call facts the transports hand the core, beside the wire messages of
:mod:`tacforcing.client.protocol.messages` (which the core takes and returns as they are)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CallContext:
    """Per-call facts from the transport: the caller's deadline (``time.monotonic()`` seconds)."""

    deadline: float | None = None
