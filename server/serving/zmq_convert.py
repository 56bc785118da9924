"""ZeroMQ (msgpack) message maps <-> core messages (protos/ZMQ_SPEC.md). Same fields as the protos."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from tacforcing.client.protocol.tensors import Jpeg, TensorError, check_shape, from_raw
from tacforcing.server.serving.errors import ServingError, invalid
from tacforcing.server.serving.messages import (
    BlockReply,
    EndSession,
    EndSessionReply,
    GetServerInfo,
    PushTactile,
    Reply,
    Request,
    ServerInfo,
    StartChunk,
)

DTYPE_NAMES = {"uint8": "|u1", "int32": "<i4", "int64": "<i8", "float16": "<f2", "float32": "<f4", "float64": "<f8"}


def _field(msg: dict, key: str, kind: type | tuple[type, ...], default: Any = ...) -> Any:
    if key not in msg or msg[key] is None:
        if default is ...:
            raise invalid(f"{key}: required")
        return default
    value = msg[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise invalid(f"{key}: wrong type {type(value).__name__}")
    return value


def _tensor_map(name: str, value: dict) -> np.ndarray | Jpeg:
    """The map form of a Tensor: {dtype, shape, data, encoding}, as in the proto."""
    try:
        shape = check_shape(_field(value, "shape", list))
        data = _field(value, "data", bytes)
        dtype = _field(value, "dtype", str)
        encoding = _field(value, "encoding", str, "raw")
        if encoding == "jpeg":
            if dtype != "uint8":
                raise invalid(f"{name}: a JPEG tensor must have dtype uint8")
            return Jpeg(data, shape)
        if encoding != "raw" or dtype not in DTYPE_NAMES:
            raise invalid(f"{name}: unknown encoding {encoding!r} or dtype {dtype!r}")
        return from_raw(np.dtype(DTYPE_NAMES[dtype]), shape, data)
    except (TensorError, TypeError, ValueError) as exc:
        if isinstance(exc, ServingError):
            raise
        raise invalid(f"{name}: {exc}") from None


def _tensor(msg: dict, key: str, required: bool = False) -> Any:
    value = msg.get(key)
    if value is None:
        if required:
            raise invalid(f"{key}: required")
        return None
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, dict):
        return _tensor_map(key, value)
    raise invalid(f"{key}: expected an ndarray (ext type 1) or a tensor map")


def _images(msg: dict) -> dict:
    images = _field(msg, "images", dict)
    if not all(isinstance(k, str) for k in images):
        raise invalid("images: keys must be camera names")
    return {name: _tensor(images, name, required=True) for name in images}


def request_from_map(op: str, msg: dict) -> Request:
    if op == "get_server_info":
        return GetServerInfo()
    if op == "start_chunk":
        return StartChunk(_field(msg, "session_id", str, ""), _field(msg, "sequence", int), _images(msg),
                          _tensor(msg, "proprio", required=True), _field(msg, "instruction", str, ""),
                          _tensor(msg, "tactile"), _field(msg, "seed", int, None))
    if op == "push_tactile":
        return PushTactile(_field(msg, "session_id", str), _field(msg, "sequence", int),
                           _field(msg, "chunk_id", int), _tensor(msg, "tactile"))
    if op == "end_session":
        return EndSession(_field(msg, "session_id", str))
    raise invalid(f"unknown op {op!r}")


def _spec(dtype: str, shape: tuple[int, ...]) -> dict:
    return {"dtype": dtype, "shape": list(shape)}


def info_to_map(info: ServerInfo) -> dict:
    out = asdict(info)
    limits = ("max_message_bytes", "max_sessions", "session_ttl_s", "max_session_age_s", "max_instruction_bytes")
    out["limits"] = {k: out.pop(k) for k in limits}
    out["cameras"] = [{"name": n, "image": _spec("uint8", s)} for n, s in info.cameras.items()]
    out["proprio"] = _spec("float32", out.pop("proprio_shape"))
    out["tactile"] = _spec("float32", out.pop("tactile_shape"))
    out["image_encodings"] = list(info.image_encodings)
    return out


def reply_to_map(reply: Reply) -> dict:
    if isinstance(reply, ServerInfo):
        return info_to_map(reply)
    if isinstance(reply, BlockReply):
        out = asdict(reply)
        out["actions"] = np.asarray(reply.actions, np.float32)
        return out
    if isinstance(reply, EndSessionReply):
        return asdict(reply)
    raise TypeError(f"no map form for {type(reply).__name__}")
