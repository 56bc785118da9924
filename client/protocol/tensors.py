"""numpy <-> ``tacforcing.v1.Tensor`` (RAW little-endian C order; JPEG bytes passed through).

Decoding checks everything a hostile peer could get wrong (unknown dtype, negative or huge shapes,
a byte count that does not match) and raises :class:`TensorError`, never anything else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tacforcing.client.protocol import policy_pb2 as pb

MAX_DIMS = 8

DTYPES: dict[int, np.dtype] = {
    pb.DTYPE_UINT8: np.dtype("|u1"),
    pb.DTYPE_INT32: np.dtype("<i4"),
    pb.DTYPE_INT64: np.dtype("<i8"),
    pb.DTYPE_FLOAT16: np.dtype("<f2"),
    pb.DTYPE_FLOAT32: np.dtype("<f4"),
    pb.DTYPE_FLOAT64: np.dtype("<f8"),
}
_BY_NAME = {dt.name: code for code, dt in DTYPES.items()}
_BY_DTYPE = {dt: code for code, dt in DTYPES.items()}  # the common case: no dtype.name (~3 us)
DTYPE_NAMES: dict[int, str] = {code: dt.name for code, dt in DTYPES.items()}


class TensorError(ValueError):
    """A tensor on the wire is malformed."""


@dataclass(frozen=True)
class Jpeg:
    """A still-encoded camera image: the receiver decodes it and checks ``shape``."""

    data: bytes
    shape: tuple[int, ...]


def dtype_code(dtype: np.dtype | str) -> int:
    if isinstance(dtype, np.dtype) and dtype in _BY_DTYPE:
        return _BY_DTYPE[dtype]
    name = np.dtype(dtype).name
    if name not in _BY_NAME:
        raise TensorError(f"dtype {name} is not supported on the wire (use one of {sorted(_BY_NAME)})")
    return _BY_NAME[name]


def to_proto(array: np.ndarray, out: pb.Tensor | None = None) -> pb.Tensor:
    """Encode ``array`` as a RAW tensor (into ``out`` when given, e.g. a request field)."""
    array = np.asarray(array)
    code = dtype_code(array.dtype)
    msg = pb.Tensor() if out is None else out
    msg.dtype = code
    msg.shape[:] = array.shape
    wire = DTYPES[code]
    # tobytes() writes C order whatever the layout; only another byte order needs a converted copy
    msg.data = (array if array.dtype == wire else array.astype(wire)).tobytes()
    msg.encoding = pb.ENCODING_RAW
    return msg


def jpeg_to_proto(data: bytes, shape: tuple[int, int, int], out: pb.Tensor | None = None) -> pb.Tensor:
    """A JPEG-encoded uint8 (h, w, 3) image; ``shape`` is what it must decode to."""
    msg = pb.Tensor() if out is None else out
    msg.dtype, msg.encoding, msg.data = pb.DTYPE_UINT8, pb.ENCODING_JPEG, bytes(data)
    msg.shape[:] = shape
    return msg


def check_shape(shape: list[int] | tuple[int, ...]) -> tuple[int, ...]:
    """``shape`` as a tuple, after checking its rank and sizes; its items must already be ints (a
    proto's repeated int64, a msgpack list checked by the caller)."""
    dims = tuple(shape)
    if len(dims) > MAX_DIMS:
        raise TensorError(f"bad tensor shape {dims}")
    for d in dims:  # a loop over a few dims: cheaper than min() and max() on every tensor
        if d < 0 or d > 1 << 31:
            raise TensorError(f"bad tensor shape {dims}")
    return dims


def from_raw(dtype: np.dtype, shape: tuple[int, ...], data: bytes) -> np.ndarray:
    """A read-only array over ``data`` after checking the byte count."""
    # math.prod: exact (np.prod's int64 could wrap for a hostile shape) and ~25x cheaper.
    expected = math.prod(shape) * dtype.itemsize
    if len(data) != expected:
        raise TensorError(
            f"tensor data has {len(data)} bytes, shape {list(shape)} of {dtype.name} needs {expected}"
        )
    return np.ndarray(shape, dtype, data)  # frombuffer + reshape in one call: a view all the same


def from_proto(msg: pb.Tensor) -> np.ndarray | Jpeg:
    """Decode a Tensor: an ndarray for RAW, a :class:`Jpeg` for JPEG (the server decodes those)."""
    if msg.dtype not in DTYPES:
        raise TensorError(f"unknown or unset tensor dtype {msg.dtype}")
    shape = check_shape(msg.shape[:])  # a slice copies in C; iterating the container is ~7x slower
    if msg.encoding == pb.ENCODING_JPEG:
        if msg.dtype != pb.DTYPE_UINT8:
            raise TensorError("a JPEG tensor must have dtype uint8")
        return Jpeg(bytes(msg.data), shape)
    if msg.encoding != pb.ENCODING_RAW:
        raise TensorError(f"unknown tensor encoding {msg.encoding}")
    return from_raw(DTYPES[msg.dtype], shape, msg.data)
