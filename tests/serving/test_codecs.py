"""The wire codecs: msgpack ndarrays (no objects, no pickle) and proto Tensors; the client side is light."""

from __future__ import annotations

import subprocess
import sys

import msgpack
import numpy as np
import pytest

from tacforcing.client.protocol import msgpack_ndarray as mc
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.tensors import Jpeg, TensorError, from_proto, jpeg_to_proto, to_proto


@pytest.mark.parametrize("dtype", ["uint8", "float32", "float64", "int64", "bool", ">f4"])
def test_ndarray_round_trip(dtype):
    a = (np.arange(24).reshape(2, 3, 4) % 2).astype(dtype)
    out = mc.unpackb(mc.packb({"a": a, "nested": [a[0]]}))
    np.testing.assert_array_equal(out["a"], a)
    assert out["a"].dtype == a.dtype.newbyteorder("<") and out["nested"][0].shape == (3, 4)


@pytest.mark.parametrize(
    "bad",
    [
        np.array([object()]),
        np.array(["text"]),
        np.zeros(2, dtype="V4"),
        np.array(["2020-01-01"], dtype="datetime64[D]"),
    ],
)
def test_non_numeric_arrays_are_refused(bad):
    with pytest.raises(mc.CodecError):
        mc.packb(bad)


def _ext(payload: list) -> bytes:
    return msgpack.packb(msgpack.ExtType(mc.NDARRAY_EXT, msgpack.packb(payload)))


@pytest.mark.parametrize(
    "data",
    [
        _ext(["|O", [1], b"\x00" * 8]),  # object dtype from a peer
        _ext(["<f4", [2], b"\x00" * 4]),  # too few bytes
        _ext(["<f4", [-1], b""]),  # negative dim
        _ext(["<f4", [1]]),  # missing field
        msgpack.packb(msgpack.ExtType(9, b"x")),  # unknown ext type
        b"\x80\x80",  # trailing bytes
    ],
)
def test_hostile_payloads_raise_codec_error(data):
    with pytest.raises(mc.CodecError):
        mc.unpackb(data)


def test_size_cap():
    with pytest.raises(mc.CodecError, match="exceeds"):
        mc.unpackb(mc.packb(np.zeros(1000, np.float32)), max_bytes=100)


def test_proto_tensor_round_trip_and_errors():
    a = np.random.default_rng(0).standard_normal((3, 2)).astype(np.float32)
    np.testing.assert_array_equal(from_proto(to_proto(a)), a)
    assert isinstance(from_proto(jpeg_to_proto(b"\xff\xd8", (4, 4, 3))), Jpeg)
    with pytest.raises(TensorError):
        to_proto(np.array([object()]))
    with pytest.raises(TensorError):
        from_proto(pb.Tensor(dtype=pb.DTYPE_FLOAT32, shape=[3], data=b"\x00" * 4))
    with pytest.raises(TensorError):
        from_proto(pb.Tensor(dtype=pb.DTYPE_FLOAT32, shape=[2], data=b"\x00" * 8, encoding=pb.ENCODING_JPEG))


def test_protocol_package_imports_no_torch_or_server():
    code = (
        "import tacforcing.client.protocol.policy_pb2_grpc, tacforcing.client.protocol.tensors, "
        "tacforcing.client.protocol.msgpack_codec, tacforcing.client.protocol.proto_codec, sys; print(' '.join(sys.modules))"
    )
    loaded = set(
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.split()
    )
    assert not {"torch", "cv2", "mujoco"} & loaded
    assert not [m for m in loaded if m.startswith(("tacforcing.server", "tacforcing.sim"))]


@pytest.mark.parametrize("dtype", ["uint8", "int32", "int64", "float16", "float32", "float64", ">f4", ">i8"])
def test_proto_tensor_decodes_to_a_read_only_copy(dtype):
    a = np.arange(24).reshape(2, 3, 4).astype(dtype)
    wire = pb.Tensor.FromString(to_proto(a).SerializeToString())
    out = from_proto(wire)
    np.testing.assert_array_equal(out, a)
    assert out.dtype == a.dtype.newbyteorder("<") and out.shape == a.shape
    assert not out.flags.writeable and not np.shares_memory(out, a)  # neither side can touch the other's


def test_proto_tensor_encodes_non_contiguous_arrays_in_c_order():
    a = np.arange(12, dtype=np.float32).reshape(3, 4).T
    np.testing.assert_array_equal(from_proto(to_proto(a)), a)


def test_proto_tensor_shape_whose_size_overflows_int64_is_a_tensor_error():
    # 2**31 * 2**31 * 4 wraps to 0 in int64: the byte count must be checked exactly.
    with pytest.raises(TensorError, match="bytes"):
        from_proto(pb.Tensor(dtype=pb.DTYPE_UINT8, shape=[1 << 31, 1 << 31, 4], data=b""))
