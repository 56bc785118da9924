"""Property-based fuzz of both request decoders (hypothesis): no crash, nothing invalid accepted,
and a concurrent session's blocks unchanged by whatever the fuzzer sends."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from google.protobuf.message import DecodeError
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tacforcing.client.protocol import msgpack_codec, proto_codec
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.protocol.messages import PushTactile, StartChunk
from tacforcing.server.serving import validation
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.sessions import SessionStore
from tacforcing.server.serving.zmq_service import _decode
from tests.serving.helpers import episode_inputs

# 600 msgpack + 1500 protobuf cases in the default run (CI)
MSGPACK = settings(max_examples=600, deadline=None, suppress_health_check=list(HealthCheck))
PROTOBUF = settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
KEYS = sorted(msgpack_codec.ENVELOPE_KEYS.union(*msgpack_codec.FIELDS.values())) + ["junk"]
scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(2**64) + 1, 2**64 - 1)
    | st.floats()
    | st.text(max_size=8)
    | st.binary(max_size=16)
)
ndarrays = st.builds(
    lambda t, shape, n: msgpack.ExtType(1, msgpack.packb([t, shape, b"\0" * n], use_bin_type=True)),
    st.sampled_from(["<f4", "|u1", "|O", "<f8", "x"]),
    st.lists(st.integers(-1, 6), max_size=5),
    st.integers(0, 64),
)
values = st.recursive(
    scalars | ndarrays,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=6,
)
maps = st.dictionaries(st.sampled_from(KEYS), values, max_size=9).map(
    lambda m: {**m, "op": m.get("op") if isinstance(m.get("op"), str) else "push_tactile"}
)


@pytest.fixture(scope="module")
def served(policy):
    """A core with one live session whose next block is known from serving it alone."""
    policy.model.batch_invariant = True
    core = new_core(policy, SessionStore(max_sessions=8, ttl_s=3600.0))
    obs, frames = episode_inputs(policy.config, 0)
    first = core.handle(StartChunk("", 1, obs["images"], obs["proprio"], obs["instruction"], frames[0], 9))
    state, _ = policy.start(obs, frames[0], 9)
    _, expected = policy.step(state, frames[1])
    yield core, first, frames[1], expected
    core.batcher.stop()


def _accepted_is_valid(core, request) -> None:
    """What got past the decoder either passes validation or is refused with a PolicyError."""
    try:
        if isinstance(request, StartChunk):
            validation.validate_start(core.config, request)
        elif isinstance(request, PushTactile):
            validation.validate_push(core.config, request)
        core.handle(request)
    except PolicyError:
        pass


@MSGPACK
@given(msg=maps)
def test_msgpack_decoder(served, msg):
    core = served[0]
    try:
        frame = msgpack.packb(msg, use_bin_type=True)
    except (TypeError, ValueError, OverflowError):
        return
    head, decoded = _decode(frame, 1 << 20)
    assert not set(head) - {"op", "id"}
    if isinstance(decoded, PolicyError):
        return
    try:
        request = msgpack_codec.request_from_map(decoded["op"], decoded)
    except PolicyError:
        return
    _accepted_is_valid(core, request)


@PROTOBUF
@given(data=st.binary(max_size=256), flips=st.lists(st.integers(0, 4095), max_size=6))
def test_protobuf_decoder(served, data, flips):
    core = served[0]
    # another session's id (an anonymous caller may drive any session it names: that is not fuzz)
    seed = pb.StartChunkRequest(session_id="f" * 32, sequence=7, instruction="x").SerializeToString()
    raw = bytearray(seed + data)
    for f in flips:
        raw[f % len(raw)] ^= 0xFF
    for kind, decode in (
        (pb.StartChunkRequest, proto_codec.start_from_proto),
        (pb.PushTactileRequest, proto_codec.push_from_proto),
    ):
        try:
            request = decode(kind.FromString(bytes(raw)))
        except (DecodeError, PolicyError):
            continue
        _accepted_is_valid(core, request)


def test_the_concurrent_session_is_unchanged(served, policy):
    # runs after the fuzz tests of this module: the live session was never touched by them
    core, first, frame, expected = served
    block = core.handle(PushTactile(first.session_id, 2, 1, frame))
    assert (block.block_index, block.replayed) == (2, False)
    np.testing.assert_array_equal(block.actions, expected)
