"""msgpack with an ndarray extension type, the byte layer of the ZeroMQ transport (protos/ZMQ_SPEC.md).

Ext type 1 payload = msgpack array ``[typestr, shape, data]``: ``typestr`` one of :data:`TYPESTRS`
(numpy array-interface strings, little-endian), ``shape`` a list of ints, ``data`` the C-order bytes.
Only plain numeric and bool arrays travel: object, string, void and datetime arrays are refused on
both sides, and nothing is ever pickled (unpickling a peer's bytes runs the peer's code).
"""

from __future__ import annotations

import datetime
from typing import Any

import msgpack
import numpy as np

NDARRAY_EXT = 1
TYPESTRS = ("|b1", "|u1", "|i1", "<u2", "<i2", "<u4", "<i4", "<u8", "<i8", "<f2", "<f4", "<f8")
_ALLOWED = {np.dtype(t) for t in TYPESTRS}
MAX_DIMS = 8


class CodecError(ValueError):
    """A message could not be encoded or decoded (a malformed one: INVALID_ARGUMENT)."""


class OversizeError(CodecError):
    """A message longer than the receiver's limit (RESOURCE_EXHAUSTED)."""


class BadValue:
    """Where a value could not be decoded (an ndarray, an ext type), in a leniently decoded message:
    the rest of the message, ``op`` and ``id`` included, is still read (see :func:`unpack_lenient`)."""

    def __init__(self, error: CodecError) -> None:
        self.error = error


def _encode_array(array: np.ndarray) -> msgpack.ExtType:
    dtype = array.dtype.newbyteorder("<") if array.dtype.byteorder == ">" else array.dtype
    if dtype not in _ALLOWED:
        raise CodecError(f"arrays of dtype {array.dtype} cannot be sent (numeric and bool only; no objects)")
    # A view of the elements, not a copy (msgpack packs any buffer as bin).
    data = memoryview(np.ascontiguousarray(array, dtype=dtype).reshape(-1).view(np.uint8))
    return msgpack.ExtType(NDARRAY_EXT, msgpack.packb([dtype.str, list(array.shape), data]))


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return _encode_array(obj)
    if isinstance(obj, np.generic):  # numpy scalars travel as plain msgpack numbers/bools
        return obj.item()
    raise CodecError(f"cannot encode {type(obj).__name__}")


def _decode_array(payload: bytes) -> np.ndarray:
    try:
        typestr, shape, data = msgpack.unpackb(payload, raw=False)
        dtype = np.dtype(typestr) if typestr in TYPESTRS else None
    except (ValueError, TypeError, msgpack.ExtraData) as exc:
        raise CodecError(f"malformed ndarray payload: {exc}") from None
    if dtype is None:
        raise CodecError(f"ndarray typestr {typestr!r} not allowed (one of {TYPESTRS})")
    if (
        not isinstance(shape, list)
        or len(shape) > MAX_DIMS
        or not all(isinstance(d, int) and 0 <= d < 1 << 31 for d in shape)
    ):
        raise CodecError(f"bad ndarray shape {shape!r}")
    if not isinstance(data, bytes) or len(data) != int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise CodecError(f"ndarray data does not match shape {shape} of {typestr}")
    return np.frombuffer(data, dtype=dtype).reshape(shape)


def _ext_hook(code: int, payload: bytes) -> Any:
    if code != NDARRAY_EXT:
        raise CodecError(f"unknown msgpack ext type {code}")
    return _decode_array(payload)


def packb(obj: Any) -> bytes:
    """Encode ``obj`` (dicts, lists, str, bytes, numbers, bools, None, ndarrays)."""
    try:
        return msgpack.packb(obj, default=_default, use_bin_type=True)
    except (TypeError, ValueError, OverflowError) as exc:
        raise CodecError(str(exc)) from None


def _check_size(data: bytes, max_bytes: int | None) -> None:
    if max_bytes is not None and len(data) > max_bytes:
        raise OversizeError(f"message of {len(data)} bytes exceeds the {max_bytes}-byte limit")


def _unpack(data: bytes, ext_hook: Any) -> Any:
    try:
        # msgpack decodes ext type -1 (timestamp) itself, never calling ext_hook: timestamp=3 makes
        # it a datetime, which :func:`first_error` refuses like any other foreign ext type.
        return msgpack.unpackb(data, ext_hook=ext_hook, raw=False, strict_map_key=True, timestamp=3)
    except CodecError:
        raise
    except (ValueError, TypeError, msgpack.UnpackException, msgpack.ExtraData, RecursionError) as exc:
        raise CodecError(f"malformed msgpack message: {type(exc).__name__}") from None


def unpackb(data: bytes, max_bytes: int | None = None) -> Any:
    """Decode one message; raises :class:`CodecError` on anything malformed (:class:`OversizeError`
    when over ``max_bytes``)."""
    _check_size(data, max_bytes)
    return _unpack(data, _ext_hook)


def _lenient_hook(code: int, payload: bytes) -> Any:
    try:
        return _ext_hook(code, payload)
    except CodecError as exc:
        return BadValue(exc)


def unpack_lenient(data: bytes, max_bytes: int | None = None) -> Any:
    """Decode one message, leaving a :class:`BadValue` where an ext value (ndarray or other) is bad,
    so a reply can still echo the message's ``op`` and ``id``. Raises :class:`CodecError` only when
    the msgpack structure itself is broken, :class:`OversizeError` when over ``max_bytes``."""
    _check_size(data, max_bytes)
    return _unpack(data, _lenient_hook)


def first_error(value: Any) -> CodecError | None:
    """The first undecodable value (a :class:`BadValue` or a msgpack timestamp) anywhere in
    ``value`` (walked without recursion: a hostile message may nest deeply)."""
    todo = [value]
    while todo:
        item = todo.pop()
        if isinstance(item, BadValue):
            return item.error
        if isinstance(item, datetime.datetime):
            return CodecError("msgpack ext type -1 (timestamp) is not part of this protocol")
        if isinstance(item, dict):
            todo.extend(item.values())
        elif isinstance(item, list):
            todo.extend(item)
    return None


def peek_head(data: bytes) -> dict:
    """``op`` and ``id`` of a message too large to decode, read without decoding its other values
    (an empty dict when the frame does not start as a map)."""
    reader = msgpack.Unpacker(raw=False, ext_hook=_lenient_hook, timestamp=3, max_buffer_size=len(data) + 1)
    reader.feed(data)
    head: dict = {}
    try:
        for _ in range(reader.read_map_header()):
            key = reader.unpack()
            if key in ("op", "id") and key not in head:
                head[key] = reader.unpack()
            else:
                reader.skip()
            if len(head) == 2:
                break
    except (ValueError, TypeError, msgpack.UnpackException, msgpack.ExtraData, RecursionError, StopIteration):
        pass
    return head
