"""The ``Stream`` messages: the bytes on the wire, and what each side decodes from them.

The codec fills nested messages in place and decodes arrays as views: these tests pin that the
bytes are those of the plainly built message and that a decoded array is an equal, read-only copy
that shares no memory with the sender's.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import proto_codec, stream_codec
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Block, PushTactile, StartChunk, Timing
from tacforcing.client.protocol.tensors import Jpeg

RNG = np.random.default_rng(0)
TACTILE = RNG.standard_normal((4, 5, 16, 16)).astype(np.float32)
ACTIONS = RNG.standard_normal((5, 16)).astype(np.float32)


def _raw(a: np.ndarray) -> pb.Tensor:
    return pb.Tensor(dtype=pb.DTYPE_FLOAT32, shape=a.shape, data=a.tobytes(), encoding=pb.ENCODING_RAW)


def _wire(msg: object, kind: type) -> object:
    return kind.FromString(msg.SerializeToString())  # type: ignore[attr-defined]


def _assert_received(got: np.ndarray, sent: np.ndarray) -> None:
    np.testing.assert_array_equal(got, sent)
    assert got.dtype == sent.dtype and got.shape == sent.shape
    assert not got.flags.writeable and not np.shares_memory(got, sent)


@pytest.mark.parametrize(
    "push",
    [PushTactile("s" * 32, 7, 2, TACTILE), PushTactile("s" * 32, 7, 2, None), PushTactile("", 0, 0, None)],
)
def test_push_request_bytes_are_those_of_the_plain_message(push):
    tactile = {} if push.tactile is None else {"tactile": _raw(push.tactile)}
    plain = pb.StreamRequest(
        push_tactile=pb.PushTactileRequest(
            session_id=push.session_id, sequence=push.sequence, chunk_id=push.chunk_id, **tactile
        ),
        timeout_ms=2500,
    )
    msg = stream_codec.request_to_proto(push, 2.5)
    assert msg.WhichOneof("request") == "push_tactile"  # set even when every field is a default
    assert msg.SerializeToString() == plain.SerializeToString()


def test_push_request_decodes_to_what_was_sent():
    push = PushTactile("s" * 32, 7, 2, TACTILE)
    got, timeout_s = stream_codec.request_from_proto(
        _wire(stream_codec.request_to_proto(push, 2.5), pb.StreamRequest)
    )
    assert (got.session_id, got.sequence, got.chunk_id, timeout_s) == ("s" * 32, 7, 2, 2.5)
    _assert_received(got.tactile, TACTILE)


@pytest.mark.parametrize("seed", [None, 0, 42])
def test_start_request_is_the_unary_message_and_decodes_to_what_was_sent(seed):
    image = RNG.integers(0, 255, (8, 8, 3), dtype=np.uint8)
    proprio, last = RNG.standard_normal(6).astype(np.float32), RNG.standard_normal(16).astype(np.float32)
    start = StartChunk(
        "", 1, {"top": image, "wrist": Jpeg(b"\xff\xd8jpeg", (8, 8, 3))}, proprio, "pick", TACTILE, seed,
        request_id="r1", open_session_id="o" * 32, last_action=last,
    )  # fmt: skip
    msg = stream_codec.request_to_proto(start)
    assert msg.WhichOneof("request") == "start_chunk" and msg.timeout_ms == 0
    assert msg.start_chunk == proto_codec.start_to_proto(start)
    got, timeout_s = stream_codec.request_from_proto(_wire(msg, pb.StreamRequest))
    assert timeout_s is None and got.seed == seed
    assert (got.instruction, got.request_id, got.open_session_id) == ("pick", "r1", "o" * 32)
    assert got.images["wrist"] == Jpeg(b"\xff\xd8jpeg", (8, 8, 3))
    for received, sent in [(got.images["top"], image), (got.proprio, proprio), (got.tactile, TACTILE)]:
        _assert_received(received, sent)
    _assert_received(got.last_action, last)


@pytest.mark.parametrize("timing, flow_times", [(Timing(10, 20, 30, 2), (0.5, 0.25, 0.125)), (Timing(), ())])
def test_block_reply_bytes_are_those_of_the_plain_message(timing, flow_times):
    block = Block("s" * 32, 9, 3, 2, 5, ACTIONS, False, 11, True, timing, flow_times)
    plain = pb.StreamReply(
        block=pb.BlockReply(
            session_id="s" * 32, sequence=9, chunk_id=3, block_index=2, first_step=5, last_block=False,
            seed=11, replayed=True, flow_times=list(flow_times), actions=_raw(ACTIONS),
            timing=pb.Timing(queue_us=timing.queue_us, compute_us=timing.compute_us,
                             total_us=timing.total_us, batch_size=timing.batch_size),
        )
    )  # fmt: skip
    msg = stream_codec.block_reply(block)
    assert msg.block.HasField("timing")  # zeros included, as before
    assert msg.SerializeToString() == plain.SerializeToString()
    assert msg.block == proto_codec.block_to_proto(block)


def test_block_reply_decodes_to_what_was_sent():
    block = Block("s" * 32, 9, 3, 2, 5, ACTIONS, True, 11, False, Timing(10, 20, 30, 2), (0.5, 0.25))
    reply = _wire(stream_codec.block_reply(block), pb.StreamReply)
    got = stream_codec.reply_from_proto(reply)
    assert replace(got, actions=None) == replace(block, actions=None)
    assert all(type(x) is float for x in got.flow_times) and isinstance(got.flow_times, tuple)
    _assert_received(got.actions, ACTIONS)


def test_an_error_reply_decodes_to_the_error_and_an_empty_reply_is_refused():
    reply = _wire(stream_codec.error_reply(Code.NOT_FOUND, "session 'x' is unknown"), pb.StreamReply)
    got = stream_codec.reply_from_proto(reply)
    assert isinstance(got, PolicyError)
    assert (got.code, got.message) == (Code.NOT_FOUND, "session 'x' is unknown")
    with pytest.raises(PolicyError, match="neither block nor error") as exc:
        stream_codec.reply_from_proto(pb.StreamReply())
    assert exc.value.code == Code.INVALID_ARGUMENT
