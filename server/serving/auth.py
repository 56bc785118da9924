"""Who is calling: credentials name a *principal*, and a session belongs to the principal that opened it.

- Tokens: ``--token T`` (one principal, named :data:`TOKEN_PRINCIPAL`) and ``--token-file FILE``
  (one ``principal token`` pair a line, ``#`` comments: several robots, several tokens). gRPC carries
  the token as ``authorization: Bearer <token>`` (the scheme is case-insensitive, RFC 6750),
  ZeroMQ in each request's ``token``.
- mutual TLS (gRPC): the client certificate's subject, when no token table is configured.
- CURVE (ZeroMQ): the client's public key (Z85), when no token table is configured.
- Nothing configured: every caller is the anonymous principal ``""`` and may touch any session whose
  id it knows (ids are 128-bit random; that was the only protection before principals).

The gRPC health service stays open so orchestrators can probe without a secret; it reveals nothing
but SERVING / NOT_SERVING.
"""

from __future__ import annotations

import hmac
from collections.abc import Callable, Iterable
from pathlib import Path

import grpc

OPEN_PREFIXES = ("/grpc.health.v1.Health/",)
TOKEN_PRINCIPAL = "token"  # the principal of the single ``--token``
ANONYMOUS = ""


class TokenTable:
    """token -> principal; lookups compare every token in constant time (no timing side channel)."""

    def __init__(self, pairs: Iterable[tuple[str, str]] = ()) -> None:
        self._pairs = [(principal, token.encode()) for principal, token in pairs]
        if any(not token for _, token in self._pairs):
            raise ValueError("an empty token would let anyone in")
        if len({token for _, token in self._pairs}) != len(self._pairs):
            raise ValueError("two principals share a token: a token must name one principal")

    def __bool__(self) -> bool:
        return bool(self._pairs)

    def principal(self, presented: str | None) -> str | None:
        """The principal ``presented`` names, or None (no or unknown token)."""
        if presented is None:
            return None
        given, found = presented.encode(), None
        for principal, token in self._pairs:  # no early exit: every token is compared
            if hmac.compare_digest(token, given):
                found = principal
        return found


def tokens(token: str | None = None, token_file: Path | None = None) -> tuple[tuple[str, str], ...]:
    """The (principal, token) pairs of ``--token`` and ``--token-file``."""
    pairs = [(TOKEN_PRINCIPAL, token)] if token else []
    if token_file is not None:
        for n, line in enumerate(Path(token_file).read_text().splitlines(), 1):
            words = line.split("#", 1)[0].split()
            if not words:
                continue
            if len(words) != 2:
                raise ValueError(f"{token_file}:{n}: expected 'principal token'")
            pairs.append((words[0], words[1]))
    return tuple(pairs)


def token_ok(expected: str, presented: str | None) -> bool:
    """Constant-time comparison (a timing side channel would leak the token byte by byte)."""
    return presented is not None and hmac.compare_digest(expected.encode(), presented.encode())


def bearer(metadata: tuple | None) -> str | None:
    for key, value in metadata or ():
        if key == "authorization" and isinstance(value, str):
            scheme, _, credentials = value.partition(" ")
            if scheme.lower() == "bearer" and credentials:
                return credentials.strip()
    return None


def tls_subject(context: grpc.ServicerContext) -> str | None:
    """The verified client certificate's subject (mutual TLS), or None."""
    auth = context.auth_context() or {}
    for key in ("x509_subject", "x509_common_name"):
        if auth.get(key):
            return auth[key][0].decode(errors="replace")
    return None


def grpc_principal(table: TokenTable, context: grpc.ServicerContext) -> str:
    """The caller of an admitted call (the interceptor already refused unknown tokens)."""
    if table:
        return table.principal(bearer(tuple(context.invocation_metadata()))) or ANONYMOUS
    return tls_subject(context) or ANONYMOUS


def _refuse(request: object, context: grpc.ServicerContext) -> None:
    context.abort(grpc.StatusCode.UNAUTHENTICATED, "missing or wrong bearer token (metadata 'authorization')")


def _refuse_stream(requests: object, context: grpc.ServicerContext) -> None:
    _refuse(requests, context)


class TokenAuthInterceptor(grpc.ServerInterceptor):
    def __init__(self, table: TokenTable) -> None:
        self._table = table
        self._deny = grpc.unary_unary_rpc_method_handler(_refuse)
        self._deny_stream = grpc.stream_stream_rpc_method_handler(_refuse_stream)  # reflection is bidi

    def intercept_service(self, continuation: Callable, handler_call_details: grpc.HandlerCallDetails):  # noqa: ANN201
        if handler_call_details.method.startswith(OPEN_PREFIXES):
            return continuation(handler_call_details)
        if self._table.principal(bearer(handler_call_details.invocation_metadata)) is not None:
            return continuation(handler_call_details)
        return (
            self._deny_stream if handler_call_details.method.startswith("/grpc.reflection.") else self._deny
        )
