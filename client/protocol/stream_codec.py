"""The messages of the gRPC ``Stream`` method <-> :mod:`.messages`, both directions.

A ``StreamRequest`` wraps a StartChunk or a PushTactile (plus the request's own ``timeout_ms``); a
``StreamReply`` wraps a block or an in-band error (the status the unary method would have ended
with). Decoding raises ``PolicyError(INVALID_ARGUMENT)`` naming the field, like :mod:`.proto_codec`.
"""

from __future__ import annotations

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import proto_codec as codec
from tacforcing.client.protocol.errors import Code, PolicyError, invalid
from tacforcing.client.protocol.messages import Block, PushTactile, StartChunk

StreamedRequest = StartChunk | PushTactile


def request_to_proto(request: StreamedRequest, timeout_s: float | None = None) -> pb.StreamRequest:
    timeout_ms = 0 if timeout_s is None else max(1, min(int(timeout_s * 1000), (1 << 32) - 1))
    msg = pb.StreamRequest(timeout_ms=timeout_ms)
    # Filled in place: a request built apart would be copied in, tensors and all.
    if isinstance(request, StartChunk):
        codec.start_to_proto(request, msg.start_chunk)
    else:
        codec.push_to_proto(request, msg.push_tactile)
    return msg


def request_from_proto(msg: pb.StreamRequest) -> tuple[StreamedRequest, float | None]:
    """The request and its timeout in seconds (None when the client set none)."""
    which = msg.WhichOneof("request")
    timeout_s = msg.timeout_ms / 1000 if msg.timeout_ms else None
    if which == "start_chunk":
        return codec.start_from_proto(msg.start_chunk), timeout_s
    if which == "push_tactile":
        return codec.push_from_proto(msg.push_tactile), timeout_s
    raise invalid("stream request: neither start_chunk nor push_tactile is set")


def block_reply(block: Block) -> pb.StreamReply:
    msg = pb.StreamReply()
    codec.block_to_proto(block, msg.block)  # in place, not copied in
    return msg


def error_reply(code: Code, message: str) -> pb.StreamReply:
    return pb.StreamReply(error=pb.StreamError(code=code.value, message=message))


def reply_from_proto(msg: pb.StreamReply) -> Block | PolicyError:
    """A reply's block, or its in-band error as the ``PolicyError`` the unary method would have
    raised (returned, not raised: a reply that does not decode raises, and a transport tells the
    two apart). One ``WhichOneof``: this is on every request's path."""
    which = msg.WhichOneof("reply")
    if which == "block":
        return codec.block_from_proto(msg.block)
    if which == "error":
        return PolicyError(Code.parse(msg.error.code), msg.error.message)
    raise invalid("stream reply: neither block nor error is set")
