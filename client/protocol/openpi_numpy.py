"""openpi's msgpack-numpy framing (``openpi_client.msgpack_numpy``), both directions, safely.

openpi sends an array as a msgpack map ``{b"__ndarray__": True, b"data": <bytes>, b"dtype": <typestr>,
b"shape": [...]}`` and a numpy scalar as ``{b"__npgeneric__": True, b"data": <value>, b"dtype": ...}``.
Decoding accepts only the numeric and bool typestrs of :mod:`.msgpack_ndarray` (no object, string,
void or datetime arrays, nothing pickled), checks the byte count against the shape and raises
:class:`~tacforcing.client.protocol.msgpack_ndarray.CodecError` on anything else.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

from tacforcing.client.protocol.msgpack_ndarray import MAX_DIMS, TYPESTRS, CodecError

_ARRAY, _SCALAR = b"__ndarray__", b"__npgeneric__"
_ALLOWED = {np.dtype(t).str: np.dtype(t) for t in TYPESTRS}


def _dtype(value: object) -> np.dtype:
    name = value.decode() if isinstance(value, bytes) else value
    dtype = _ALLOWED.get(name) if isinstance(name, str) else None
    if dtype is None:
        raise CodecError(f"dtype {name!r} not allowed (one of {TYPESTRS})")
    return dtype


def _array(obj: dict) -> np.ndarray:
    dtype, shape, data = _dtype(obj.get(b"dtype")), obj.get(b"shape"), obj.get(b"data")
    if (
        not isinstance(shape, list | tuple)
        or len(shape) > MAX_DIMS
        or not all(isinstance(d, int) and not isinstance(d, bool) and 0 <= d < 1 << 31 for d in shape)
    ):
        raise CodecError(f"bad ndarray shape {shape!r}")
    if not isinstance(data, bytes) or len(data) != int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise CodecError(f"ndarray data does not match shape {list(shape)} of {dtype.str}")
    return np.frombuffer(data, dtype=dtype).reshape(shape)


def _object_hook(obj: dict) -> Any:
    if obj.get(_ARRAY) is True:
        return _array(obj)
    if obj.get(_SCALAR) is True:
        value = obj.get(b"data")
        if not isinstance(value, int | float | bool):
            raise CodecError("numpy scalar data must be a number")
        return _dtype(obj.get(b"dtype")).type(value)
    return obj


def _no_ext(code: int, payload: bytes) -> Any:
    raise CodecError(f"msgpack ext type {code} is not part of openpi's framing")


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.str not in _ALLOWED:
            raise CodecError(f"arrays of dtype {obj.dtype} cannot be sent (numeric and bool only)")
        a = np.ascontiguousarray(obj)
        return {_ARRAY: True, b"data": a.tobytes(), b"dtype": a.dtype.str, b"shape": list(a.shape)}
    if isinstance(obj, np.generic):
        return obj.item()
    raise CodecError(f"cannot encode {type(obj).__name__}")


def packb(obj: Any) -> bytes:
    """Encode ``obj`` as openpi's ``msgpack_numpy.packb`` does (arrays as ``__ndarray__`` maps)."""
    try:
        return msgpack.packb(obj, default=_default, use_bin_type=True)
    except (TypeError, ValueError, OverflowError) as exc:
        raise CodecError(str(exc)) from None


def unpackb(data: bytes, max_bytes: int | None = None) -> Any:
    """Decode one openpi frame; raises :class:`CodecError` on anything malformed or oversized."""
    if max_bytes is not None and len(data) > max_bytes:
        raise CodecError(f"message of {len(data)} bytes exceeds the {max_bytes}-byte limit")
    try:
        return msgpack.unpackb(
            data, object_hook=_object_hook, ext_hook=_no_ext, raw=False, strict_map_key=True
        )
    except CodecError:
        raise
    except (ValueError, TypeError, msgpack.UnpackException, msgpack.ExtraData, RecursionError) as exc:
        raise CodecError(f"malformed msgpack message: {type(exc).__name__}") from None
