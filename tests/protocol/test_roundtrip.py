"""Every message of the wire vocabulary survives both wire formats: random instances, built from the
dataclasses' own fields and types, through protobuf bytes and through msgpack bytes, come back equal."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from tacforcing.client.protocol import msgpack_codec as mc
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import proto_codec as pc
from tacforcing.client.protocol.messages import (
    CLIENT_ONLY,
    Block,
    EndSession,
    EndSessionReply,
    GetServerInfo,
    PushTactile,
    ServerInfo,
    StartChunk,
)
from tacforcing.client.protocol.tensors import Jpeg

TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
NAMES = st.text(st.characters(whitelist_categories=("Ll", "Nd")), min_size=1, max_size=8)
UINT = st.integers(0, 2**32 - 1)
SHAPE = st.lists(st.integers(0, 2**31 - 1), max_size=4).map(tuple)
FLOAT32 = st.floats(allow_nan=False, allow_infinity=False, width=32)
TENSOR = hnp.arrays(np.float32, hnp.array_shapes(min_dims=1, max_dims=3, max_side=4), elements=FLOAT32)
IMAGE = hnp.arrays(np.uint8, st.tuples(st.integers(1, 4), st.integers(1, 4), st.just(3))) | st.builds(
    Jpeg, st.binary(min_size=1, max_size=16), st.tuples(st.integers(1, 64), st.integers(1, 64), st.just(3))
)

# One strategy per field type the messages use: a new field of a known type is covered unasked.
BY_TYPE: dict[Any, st.SearchStrategy] = {
    str: TEXT,
    int: UINT,
    float: st.floats(allow_nan=False, allow_infinity=False),
    bool: st.booleans(),
    int | None: st.none() | st.integers(0, 2**63 - 1),
    np.ndarray: TENSOR,
    np.ndarray | None: st.none() | TENSOR,
    tuple[int, ...]: SHAPE,
    tuple[float, ...]: st.lists(FLOAT32, max_size=10).map(tuple),
    tuple[str, ...]: st.lists(st.sampled_from(["raw", "jpeg"]), max_size=2).map(tuple),
    dict[str, tuple[int, ...]]: st.dictionaries(NAMES, SHAPE, min_size=1, max_size=3),
    dict[str, np.ndarray | Jpeg]: st.dictionaries(NAMES, IMAGE, max_size=3),
}


# Where the wire asks more than the annotation says: a ZeroMQ start_chunk must carry proprio.
REQUIRED = {(StartChunk, "proprio"): TENSOR}


def _strategy(cls: type, name: str, hint: Any) -> st.SearchStrategy:
    if (cls, name) in REQUIRED:
        return REQUIRED[cls, name]
    return BY_TYPE[hint] if hint in BY_TYPE else instances(hint)


def instances(cls: type) -> st.SearchStrategy:
    """Random instances of a message dataclass, every wire field drawn by its annotated type."""
    hints = typing.get_type_hints(cls)
    drawn = {
        f.name: _strategy(cls, f.name, hints[f.name])
        for f in dataclasses.fields(cls)
        if f.name not in CLIENT_ONLY
    }
    return st.builds(cls, **drawn)


def same(a: Any, b: Any) -> bool:
    """Equal, arrays by dtype, shape and bytes; dataclasses field by field."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and np.array_equal(a, b)
        )
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


PROTO = {  # message type -> (to proto, proto class, from proto)
    StartChunk: (pc.start_to_proto, pb.StartChunkRequest, pc.start_from_proto),
    PushTactile: (pc.push_to_proto, pb.PushTactileRequest, pc.push_from_proto),
    EndSession: (pc.end_to_proto, pb.EndSessionRequest, pc.end_from_proto),
    ServerInfo: (pc.info_to_proto, pb.ServerInfo, pc.info_from_proto),
    Block: (pc.block_to_proto, pb.BlockReply, pc.block_from_proto),
    EndSessionReply: (pc.end_reply_to_proto, pb.EndSessionReply, pc.end_reply_from_proto),
}
REPLIES = {ServerInfo: mc.info_from_map, Block: mc.block_from_map, EndSessionReply: mc.end_reply_from_map}
MESSAGES = st.one_of([instances(t) for t in (GetServerInfo, *PROTO)])


def through_proto(message: Any) -> Any:
    to, cls, back = PROTO[type(message)]
    return back(cls.FromString(to(message).SerializeToString()))


def through_msgpack(message: Any) -> Any:
    if type(message) in REPLIES:
        return REPLIES[type(message)](mc.unpackb(mc.packb(mc.reply_to_map(message))))
    op, fields = mc.request_to_map(message)
    received = mc.unpackb(mc.packb({"op": op, "id": 1, **fields}))
    return mc.request_from_map(mc.check_request(received), received)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(MESSAGES)
def test_every_message_round_trips_through_protobuf_and_msgpack(message):
    if type(message) in PROTO:
        assert same(through_proto(message), message)
    assert same(through_msgpack(message), message)


def test_every_message_type_is_drawn():
    """The strategy covers each request and reply type (and, being built at import, every field
    type they use: an unknown one fails the module)."""
    assert set(typing.get_args(mc.Request)) | set(typing.get_args(mc.Reply)) <= {GetServerInfo, *PROTO}
