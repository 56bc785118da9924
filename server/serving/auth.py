"""Bearer-token authentication for gRPC: an interceptor that refuses calls without the token.

The health service stays open so orchestrators (Docker HEALTHCHECK, Kubernetes probes) can probe
without a secret; it reveals nothing but SERVING / NOT_SERVING.
"""

from __future__ import annotations

import hmac
from collections.abc import Callable

import grpc

OPEN_PREFIXES = ("/grpc.health.v1.Health/",)


def token_ok(expected: str, presented: str | None) -> bool:
    """Constant-time comparison (a timing side channel would leak the token byte by byte)."""
    return presented is not None and hmac.compare_digest(expected.encode(), presented.encode())


def bearer(metadata: tuple | None) -> str | None:
    for key, value in metadata or ():
        if key == "authorization" and isinstance(value, str) and value.startswith("Bearer "):
            return value[len("Bearer ") :]
    return None


def _refuse(request: object, context: grpc.ServicerContext) -> None:
    context.abort(grpc.StatusCode.UNAUTHENTICATED, "missing or wrong bearer token (metadata 'authorization')")


def _refuse_stream(requests: object, context: grpc.ServicerContext) -> None:
    _refuse(requests, context)


class TokenAuthInterceptor(grpc.ServerInterceptor):
    def __init__(self, token: str) -> None:
        self._token = token
        self._deny = grpc.unary_unary_rpc_method_handler(_refuse)
        self._deny_stream = grpc.stream_stream_rpc_method_handler(_refuse_stream)  # reflection is bidi

    def intercept_service(self, continuation: Callable, handler_call_details: grpc.HandlerCallDetails):  # noqa: ANN201
        if handler_call_details.method.startswith(OPEN_PREFIXES):
            return continuation(handler_call_details)
        if token_ok(self._token, bearer(handler_call_details.invocation_metadata)):
            return continuation(handler_call_details)
        return (
            self._deny_stream if handler_call_details.method.startswith("/grpc.reflection.") else self._deny
        )
