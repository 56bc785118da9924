"""The bidirectional gRPC Stream method: same blocks, errors and retry rules as the unary methods;
the client falls back to unary against a server without it."""

from __future__ import annotations

import grpc
import numpy as np
import pytest

from tacforcing.client.grpc_transport import GrpcTransport
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.protocol.messages import StartChunk
from tacforcing.server.serving import grpc_stream
from tacforcing.server.serving.grpc_service import GrpcOptions
from tests.serving.helpers import TIMEOUT_S, episode_inputs


def _chunk(transport: GrpcTransport, obs, frames, seed: int):
    request = StartChunk("", 1, obs["images"], obs["proprio"], obs["instruction"], frames[0], seed)
    blocks = [transport.start_chunk(request, TIMEOUT_S)]
    for k in range(1, len(frames)):
        b = blocks[-1]
        blocks.append(transport.push_tactile(b.session_id, b.sequence + 1, b.chunk_id, frames[k], TIMEOUT_S))
    return blocks


def test_stream_gives_the_blocks_of_unary(app, policy):
    obs, frames = episode_inputs(policy.config, seed=21)
    streamed, unary = GrpcTransport(app.address("grpc")), GrpcTransport(app.address("grpc"), stream=False)
    try:
        a, b = _chunk(streamed, obs, frames, 77), _chunk(unary, obs, frames, 77)
        assert streamed.use_stream and streamed._stream is not None  # it really used the stream
    finally:
        streamed.close(), unary.close()
    assert [x.block_index for x in a] == [x.block_index for x in b]
    for x, y in zip(a, b, strict=True):
        assert (x.chunk_id, x.first_step, x.last_block, x.seed) == (
            y.chunk_id,
            y.first_step,
            y.last_block,
            y.seed,
        )
        np.testing.assert_array_equal(x.actions, y.actions)
        assert x.flow_times == y.flow_times


def test_stream_errors_and_replays_like_unary(app, policy):
    obs, frames = episode_inputs(policy.config, seed=22)
    t = GrpcTransport(app.address("grpc"))
    try:
        first = _chunk(t, obs, frames[:2], 5)
        again = t.push_tactile(first[1].session_id, first[1].sequence, 1, frames[1], TIMEOUT_S)
        assert again.replayed and np.array_equal(again.actions, first[1].actions)
        with pytest.raises(PolicyError) as stale:
            t.push_tactile(first[1].session_id, 1, 1, frames[1], TIMEOUT_S)
        assert stale.value.code == "FAILED_PRECONDITION"
        with pytest.raises(PolicyError) as unknown:  # in-band error: the stream survives it
            t.push_tactile("nope", 9, 1, frames[1], TIMEOUT_S)
        assert unknown.value.code == "NOT_FOUND"
        with pytest.raises(PolicyError) as bad:
            t.push_tactile(first[1].session_id, 9, 1, frames[1][..., :1], TIMEOUT_S)
        assert bad.value.code == "INVALID_ARGUMENT"
        stream = t._stream
        nxt = t.push_tactile(first[1].session_id, 10, 1, frames[2], TIMEOUT_S)
        assert nxt.block_index == 3 and t._stream is stream
    finally:
        t.close()


def test_stream_refuses_garbage_in_band(app):
    channel = grpc.insecure_channel(app.address("grpc"))
    raw = channel.stream_stream(
        "/tacforcing.v1.PolicyService/Stream",
        request_serializer=lambda b: b,
        response_deserializer=pb.StreamReply.FromString,
    )
    replies = list(raw(iter([b"\xff\xff\xff", pb.StreamRequest().SerializeToString()]), timeout=TIMEOUT_S))
    channel.close()
    assert [r.error.code for r in replies] == ["INVALID_ARGUMENT", "INVALID_ARGUMENT"]


def test_client_falls_back_to_unary_without_the_stream_method(make_app, policy):
    old = make_app(grpc=GrpcOptions(port=0, max_workers=8, stream=False))
    stub = pb_grpc.PolicyServiceStub(grpc.insecure_channel(old.address("grpc")))
    with pytest.raises(grpc.RpcError) as missing:
        next(stub.Stream(iter([pb.StreamRequest()]), timeout=TIMEOUT_S))
    assert missing.value.code() == grpc.StatusCode.UNIMPLEMENTED
    obs, frames = episode_inputs(policy.config, seed=23)
    t = GrpcTransport(old.address("grpc"))
    try:
        blocks = _chunk(t, obs, frames, 9)
        assert not t.use_stream
    finally:
        t.close()
    assert [b.block_index for b in blocks] == list(range(1, policy.config.num_blocks + 1))


def test_stream_reopens_after_the_server_is_gone(make_app, policy):
    obs, frames = episode_inputs(policy.config, seed=24)
    first = make_app()
    t = GrpcTransport(first.address("grpc"))
    try:
        _chunk(t, obs, frames[:2], 3)
        first.listeners["grpc"].stop(0)
        with pytest.raises(PolicyError) as gone:
            _chunk(t, obs, frames[:2], 3)
        assert gone.value.code == "UNAVAILABLE", gone.value
        assert t._stream is None and t.use_stream  # dropped, to be reopened on the next request
    finally:
        t.close()


class _Context:
    def __init__(self, left: float | None) -> None:
        self.left = left

    def time_remaining(self) -> float | None:
        return self.left


@pytest.mark.parametrize(
    "timeout_s, stream_left, expected",
    [(2.0, None, 2.0), (None, 3.0, 3.0), (2.0, 3.0, 2.0), (5.0, 3.0, 3.0), (None, None, None)],
)
def test_a_stream_request_ends_at_the_earlier_of_its_timeout_and_the_streams(
    monkeypatch, timeout_s, stream_left, expected
):
    monkeypatch.setattr(grpc_stream.time, "monotonic", lambda: 100.0)
    got = grpc_stream._deadline(timeout_s, _Context(stream_left))  # type: ignore[arg-type]
    assert got == (None if expected is None else 100.0 + expected)


def test_a_stream_without_deadlines_never_ends():
    # grpc's context reports no deadline as an infinite time remaining
    assert grpc_stream._deadline(None, _Context(float("inf"))) == float("inf")  # type: ignore[arg-type]
    assert grpc_stream._deadline(2.0, _Context(float("inf"))) < float("inf")  # type: ignore[arg-type]
