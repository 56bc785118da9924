"""ZeroMQ spec and server agree: every refusal of a frame that names op/id echoes them, codes come
from the decode error's type, and nothing outside the spec is accepted."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from tacforcing.client.protocol import msgpack_codec
from tests.serving.helpers import episode_inputs
from tests.serving.raw import zmq_exchange


def _ext(typestr, shape, data) -> msgpack.ExtType:
    return msgpack.ExtType(1, msgpack.packb([typestr, shape, data], use_bin_type=True))


def _push(tactile, **extra) -> dict:
    return {
        "op": "push_tactile",
        "id": 41,
        "session_id": "x",
        "sequence": 2,
        "chunk_id": 1,
        "tactile": tactile,
        **extra,
    }


BAD_NDARRAYS = {
    "typestr": _ext("|O", [1], b"\0" * 8),
    "byte count": _ext("<f4", [2], b"\0" * 4),
    "dims": _ext("<f4", [1] * 9, b"\0" * 4),
    "ext code": msgpack.ExtType(7, b"\0"),
}


@pytest.mark.parametrize("case", list(BAD_NDARRAYS))
def test_a_bad_ndarray_is_invalid_argument_with_op_and_id(app, case):
    reply = zmq_exchange(app.address("zmq"), msgpack.packb(_push(BAD_NDARRAYS[case]), use_bin_type=True))
    assert (reply["op"], reply["id"], reply["error"]["code"]) == ("push_tactile", 41, "INVALID_ARGUMENT")


def test_an_oversize_frame_is_resource_exhausted_with_op_and_id(app):
    big = msgpack_codec.packb(_push(np.zeros(2 << 20, np.uint8)))
    reply = zmq_exchange(app.address("zmq"), big)
    assert (reply["op"], reply["id"], reply["error"]["code"]) == ("push_tactile", 41, "RESOURCE_EXHAUSTED")


@pytest.mark.parametrize(
    "msg, what",
    [
        (_push(None, timeout_ms="100"), "timeout_ms"),
        (_push(None, timeout_ms=-1), "timeout_ms"),
        (_push(None, colour="red"), "unknown key"),
        (_push({"dtype": "float32", "shape": [1], "data": b"\0" * 4, "encoding": None}), "encoding"),
        (_push({"dtype": "float32", "shape": [1.0], "data": b"\0" * 4}), "shape"),
        (_push({"dtype": "float32", "shape": [1], "data": b"\0" * 4, "x": 1}), "tensor map"),
    ],
)
def test_fields_outside_the_spec_are_refused(app, msg, what):
    reply = zmq_exchange(app.address("zmq"), msgpack.packb(msg, use_bin_type=True))
    assert (reply["op"], reply["id"], reply["error"]["code"]) == ("push_tactile", 41, "INVALID_ARGUMENT")
    assert what in reply["error"]["message"]


def test_an_ext_minus_one_id_is_refused(app):
    frame = msgpack.packb({"op": "get_server_info", "id": msgpack.Timestamp(1)}, use_bin_type=True)
    reply = zmq_exchange(app.address("zmq"), frame)
    assert (reply["op"], reply["error"]["code"]) == (
        "get_server_info",
        "INVALID_ARGUMENT",
    ) and "id" not in reply


def test_a_frame_that_is_no_msgpack_has_no_head(app):
    reply = zmq_exchange(app.address("zmq"), b"\xc1garbage")
    assert reply["error"]["code"] == "INVALID_ARGUMENT" and "op" not in reply and "id" not in reply


def test_a_well_formed_request_still_works(app, policy):
    obs, frames = episode_inputs(policy.config, 0)
    msg = {
        "op": "start_chunk",
        "id": "s1",
        "sequence": 1,
        "images": obs["images"],
        "proprio": obs["proprio"],
        "instruction": "",
        "tactile": frames[0],
        "seed": 3,
        "request_id": "r1",
        "timeout_ms": 0,
    }
    reply = zmq_exchange(app.address("zmq"), msgpack_codec.packb(msg))
    assert reply["ok"] and (reply["op"], reply["id"], reply["block_index"]) == ("start_chunk", "s1", 1)
