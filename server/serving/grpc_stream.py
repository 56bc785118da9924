"""The gRPC ``Stream`` method: one bidirectional stream per session over the same core.

Every request on the stream gets exactly one reply, in order: the block, or the error the unary
method would have ended with (in-band, so the stream survives a bad request). The handler runs on
one server worker thread for the stream's life and calls the core directly, so a push costs no
more thread hand-offs than the core's own batcher makes.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Iterator

import grpc

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import stream_codec
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.routing import merge_header
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.messages import CallContext

log = logging.getLogger(__name__)


def _deadline(timeout_s: float | None, context: grpc.ServicerContext) -> float | None:
    """The earlier of the request's own deadline and the stream's (None: neither has one)."""
    now, left = time.monotonic(), context.time_remaining()
    if timeout_s is not None and (left is None or timeout_s < left):
        left = timeout_s
    return None if left is None else now + left  # == min(now + a, now + b): rounding is monotonic


def answer(
    core: PolicyCore,
    msg: pb.StreamRequest | None,
    context: grpc.ServicerContext,
    principal: str = "",
    header: str = "",
) -> pb.StreamReply:
    """The reply to one stream request (``None``: bytes that were not a StreamRequest); ``header``:
    the stream's ``x-session-id``, which every request on it must agree with."""
    if msg is None:
        core.refused("grpc", Code.INVALID_ARGUMENT)
        return stream_codec.error_reply(
            Code.INVALID_ARGUMENT, "request bytes are not a valid protobuf message"
        )
    try:
        try:  # refusals before the core are counted here; the core counts its own
            request, timeout_s = stream_codec.request_from_proto(msg)
            request = merge_header(request, header)
        except PolicyError as exc:
            core.refused("grpc", exc.code)
            raise
        return stream_codec.block_reply(
            core.handle(request, CallContext(_deadline(timeout_s, context), "grpc", principal))
        )
    except PolicyError as exc:
        return stream_codec.error_reply(exc.code, exc.message)
    except Exception:  # a bug: log it here, tell the client nothing but the code
        log.exception("internal error on a stream")
        return stream_codec.error_reply(Code.INTERNAL, "internal server error")


def serve_stream(
    core: PolicyCore,
    requests: Iterable[pb.StreamRequest | None],
    context: grpc.ServicerContext,
    principal: str = "",
    header: str = "",
) -> Iterator[pb.StreamReply]:
    """The replies of one stream; ``principal``: the caller, established when the stream opened;
    ``header``: the session the stream's metadata names ("" = none)."""
    for msg in requests:
        yield answer(core, msg, context, principal, header)
