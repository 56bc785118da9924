"""Session-affine routing: the session id of a gRPC call, also in its metadata (``x-session-id``).

A proxy in front of several replicas hashes this header, so every call of a session reaches the
replica that holds the session (``deploy/nginx/``). The client puts the id there
(:func:`session_header`); the server takes it from there when the body has none and refuses a
header that names another session than the body (:func:`merge_header`).
"""

from __future__ import annotations

from dataclasses import replace

from tacforcing.client.protocol.errors import invalid
from tacforcing.client.protocol.messages import EndSession, GetServerInfo, PushTactile, Request, StartChunk

SESSION_HEADER = "x-session-id"  # gRPC metadata keys are lower case


def routing_id(request: Request) -> str:
    """The session a request concerns ("" for none): an opening's ``open_session_id`` included."""
    if isinstance(request, StartChunk):
        return request.routing_id
    if isinstance(request, (PushTactile, EndSession)):
        return request.session_id
    return ""


def session_header(session_id: str) -> tuple[tuple[str, str], ...]:
    """The metadata that routes a call of ``session_id`` (none for "")."""
    return ((SESSION_HEADER, session_id),) if session_id else ()


def header_value(metadata: object) -> str:
    """The ``x-session-id`` of a call's metadata ("" when absent)."""
    for key, value in metadata or ():  # type: ignore[attr-defined]
        if key == SESSION_HEADER:
            return value if isinstance(value, str) else value.decode("ascii", "replace")
    return ""


def merge_header(request: Request, header: str) -> Request:
    """``request`` with the header's session id where its body names none; INVALID_ARGUMENT when
    both name one and they differ (a client or proxy bug: serving it could land on the wrong
    replica's view of the session)."""
    if not header or isinstance(request, GetServerInfo):
        return request
    body = routing_id(request)
    if not body:
        return replace(request, session_id=header)  # type: ignore[type-var]
    if body != header:
        raise invalid(
            f"{SESSION_HEADER} header {header[:64]!r} differs from the request's session id {body[:64]!r}"
        )
    return request
