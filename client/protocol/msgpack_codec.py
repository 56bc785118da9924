"""ZeroMQ message maps <-> :mod:`.messages`, both directions (protos/ZMQ_SPEC.md).

A request is ``{"op": <op>, "id": ..., **fields}``, a reply ``{"ok": true, "op", "id", **fields}`` or
an error map. Decoding a request raises ``PolicyError(INVALID_ARGUMENT)`` naming the field; a
transport that decodes a reply turns any error into INTERNAL. The bytes of a map are
:func:`packb` / :func:`unpackb` (msgpack with the ndarray extension of :mod:`.msgpack_ndarray`).
"""

from __future__ import annotations

from dataclasses import MISSING, asdict, fields
from typing import Any, get_type_hints

import numpy as np

from tacforcing.client.protocol.errors import Code, PolicyError, invalid
from tacforcing.client.protocol.messages import (
    BLOCK_SCALARS,
    CLIENT_ONLY,
    INFO_LIMITS,
    INFO_TENSOR_SPECS,
    Block,
    EndSession,
    EndSessionReply,
    GetServerInfo,
    PushTactile,
    Reply,
    Request,
    ServerInfo,
    StartChunk,
    Timing,
    block_of,
    field_names,
)
from tacforcing.client.protocol.msgpack_ndarray import CodecError, first_error, packb, unpackb
from tacforcing.client.protocol.tensors import DTYPE_NAMES, Jpeg, TensorError, check_shape, from_raw

__all__ = [
    "CodecError",
    "packb",
    "unpackb",
    "request_to_map",
    "request_from_map",
    "reply_to_map",
    "info_from_map",
    "block_from_map",
    "end_reply_from_map",
    "error_map",
    "error_from_map",
    "check_request",
    "reply_head",
    "timeout_ms",
]

_DTYPES = {name: np.dtype(name).newbyteorder("<") for name in DTYPE_NAMES.values()}
OPS: dict[type, str] = {
    GetServerInfo: "get_server_info",
    StartChunk: "start_chunk",
    PushTactile: "push_tactile",
    EndSession: "end_session",
}
ENVELOPE_KEYS = frozenset({"op", "id", "token", "timeout_ms"})  # any request may carry these
# and each op its message's fields; any other key is refused
FIELDS: dict[str, frozenset[str]] = {
    "ping": frozenset(),
    **{op: frozenset(field_names(t)) for t, op in OPS.items()},
}
TENSOR_KEYS = frozenset({"dtype", "shape", "data", "encoding"})
ID_TYPES = (int, str, bytes)  # an ``id`` is nil or one of these (echoed as it came)


# ---------------------------------------------------------------- envelope
def _valid_id(value: object) -> bool:
    return value is None or (isinstance(value, ID_TYPES) and not isinstance(value, bool))


def reply_head(msg: object) -> dict:
    """The ``op`` and ``id`` a reply to ``msg`` echoes: whatever of them is readable and valid."""
    if not isinstance(msg, dict):
        return {}
    head = {}
    if isinstance(msg.get("op"), str):
        head["op"] = msg["op"]
    if "id" in msg and _valid_id(msg["id"]):
        head["id"] = msg["id"]
    return head


def check_request(msg: object) -> str:
    """The op of a well-formed request map; ``PolicyError(INVALID_ARGUMENT)`` for anything else: not
    a map, no string op, unknown op or key, an ``id`` of another type, an undecodable value."""
    if not isinstance(msg, dict) or not isinstance(msg.get("op"), str):
        raise invalid("a request is a map with a string 'op'")
    op = msg["op"]
    if op not in FIELDS:
        raise invalid(f"unknown op {op[:64]!r}")
    unknown = set(msg) - ENVELOPE_KEYS - FIELDS[op]
    if unknown:
        raise invalid(f"unknown key(s) for {op}: {sorted(str(k)[:64] for k in unknown)[:8]}")
    if not _valid_id(msg.get("id")):
        raise invalid("id: must be nil, an int, a str or bin")
    if msg.get("token") is not None and not isinstance(msg["token"], str):
        raise invalid("token: must be a str")
    error = first_error(msg)
    if error is not None:
        raise invalid(str(error))
    timeout_ms(msg)
    return op


def timeout_ms(msg: dict) -> int | None:
    """The request's ``timeout_ms`` (None: absent, nil or 0 = no deadline); anything but a
    non-negative int is INVALID_ARGUMENT."""
    value = msg.get("timeout_ms")
    if value is None:
        return None
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise invalid("timeout_ms: must be a non-negative int (milliseconds)")
    return value or None


def _shallow(obj: object) -> dict:
    """A dataclass's fields as a dict without copying its arrays (``asdict`` deep-copies them)."""
    return {f.name: getattr(obj, f.name) for f in fields(obj)}  # type: ignore[arg-type]


def _field(msg: dict, key: str, kind: type | tuple[type, ...], default: Any = ...) -> Any:
    if key not in msg or msg[key] is None:
        if default is ...:
            raise invalid(f"{key}: required")
        return default
    value = msg[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise invalid(f"{key}: wrong type {type(value).__name__}")
    return value


# ---------------------------------------------------------------- tensors
def _tensor_to_map(value: np.ndarray | Jpeg | None) -> Any:
    if isinstance(value, Jpeg):
        return {"dtype": "uint8", "shape": list(value.shape), "data": value.data, "encoding": "jpeg"}
    return None if value is None else np.asarray(value)


def _tensor_from_tensor_map(name: str, value: dict) -> np.ndarray | Jpeg:
    """The map form of a Tensor: {dtype, shape, data, encoding}, as in the proto; every key present
    must be non-nil (``encoding`` may be left out: raw)."""
    if not TENSOR_KEYS.issuperset(value):
        raise invalid(f"{name}: a tensor map has only the keys {sorted(TENSOR_KEYS)}")
    dims = _field(value, "shape", list)
    if not all(isinstance(d, int) and not isinstance(d, bool) for d in dims):
        raise invalid(f"{name}: shape must be a list of ints")
    shape = check_shape(dims)
    data, dtype = _field(value, "data", bytes), _field(value, "dtype", str)
    if "encoding" in value and not isinstance(value["encoding"], str):
        raise invalid(f"{name}: encoding must be a str ('raw' or 'jpeg')")
    encoding = value.get("encoding", "raw")
    if encoding == "jpeg":
        if dtype != "uint8":
            raise invalid(f"{name}: a JPEG tensor must have dtype uint8")
        return Jpeg(data, shape)
    if encoding != "raw" or dtype not in _DTYPES:
        raise invalid(f"{name}: unknown encoding {encoding!r} or dtype {dtype!r}")
    return from_raw(_DTYPES[dtype], shape, data)


def _tensor(msg: dict, key: str, required: bool = False) -> Any:
    value = msg.get(key)
    if value is None:
        if required:
            raise invalid(f"{key}: required")
        return None
    if isinstance(value, np.ndarray):
        return value
    if not isinstance(value, dict):
        raise invalid(f"{key}: expected an ndarray (ext type 1) or a tensor map")
    try:
        return _tensor_from_tensor_map(key, value)
    except (TensorError, TypeError, ValueError) as exc:
        if isinstance(exc, PolicyError):
            raise
        raise invalid(f"{key}: {exc}") from None


def _images(msg: dict) -> dict:
    images = _field(msg, "images", dict)
    if not all(isinstance(k, str) for k in images):
        raise invalid("images: keys must be camera names")
    return {name: _tensor(images, name, required=True) for name in images}


# ---------------------------------------------------------------- requests
def request_to_map(request: Request) -> tuple[str, dict]:
    """The op name and the fields of a request map (the transport adds ``id``, deadline, token)."""
    if isinstance(request, StartChunk):
        images = {cam: _tensor_to_map(img) for cam, img in request.images.items()}
        out = {
            **_shallow(request),
            "images": images,
            "proprio": _tensor_to_map(request.proprio),
            "tactile": _tensor_to_map(request.tactile),
        }
        if request.last_action is not None:  # left out when unset (protos/ZMQ_SPEC.md)
            out["last_action"] = _tensor_to_map(request.last_action)
    elif isinstance(request, PushTactile):
        out = {**_shallow(request), "tactile": _tensor_to_map(request.tactile)}
    else:
        out = _shallow(request)
    return OPS[type(request)], out


def request_from_map(op: str, msg: dict) -> Request:
    if op == "get_server_info":
        return GetServerInfo()
    if op == "start_chunk":
        return StartChunk(
            _field(msg, "session_id", str, ""),
            _field(msg, "sequence", int),
            _images(msg),
            _tensor(msg, "proprio", required=True),
            _field(msg, "instruction", str, ""),
            _tensor(msg, "tactile"),
            _field(msg, "seed", int, None),
            _field(msg, "request_id", str, ""),
            _field(msg, "open_session_id", str, ""),
            _tensor(msg, "last_action"),
        )
    if op == "push_tactile":
        return PushTactile(
            _field(msg, "session_id", str),
            _field(msg, "sequence", int),
            _field(msg, "chunk_id", int),
            _tensor(msg, "tactile"),
        )
    if op == "end_session":
        return EndSession(_field(msg, "session_id", str))
    raise invalid(f"unknown op {op!r}")


# ---------------------------------------------------------------- replies
_TIMING = field_names(Timing)
# ServerInfo's fields the map holds under their own name; the optional ones have a default.
_INFO_PLAIN = field_names(ServerInfo, {"cameras", "image_encodings", *INFO_LIMITS, *INFO_TENSOR_SPECS})
_DEFAULTS = {f.name: f.default for t in (ServerInfo, Block) for f in fields(t) if f.default is not MISSING}
_CASTS = {n: t for n, t in get_type_hints(ServerInfo).items() if t in (float, bool)}  # an int 30 is 30.0


def _spec(dtype: str, shape: tuple[int, ...]) -> dict:
    return {"dtype": dtype, "shape": list(shape)}


def _info_to_map(info: ServerInfo) -> dict:
    out = asdict(info)
    out["limits"] = {k: out.pop(k) for k in INFO_LIMITS}
    out["cameras"] = [{"name": n, "image": _spec("uint8", s)} for n, s in info.cameras.items()]
    for name, wire in INFO_TENSOR_SPECS.items():
        out[wire] = _spec("float32", out.pop(name))
    out["image_encodings"] = list(info.image_encodings)
    return out


def _block_to_map(block: Block) -> dict:
    # The instance's own dict, in field order (the hot path: no ``asdict``, no field walk).
    out = dict(block.__dict__)
    for name in CLIENT_ONLY:
        del out[name]
    out["actions"] = np.asarray(block.actions, np.float32)
    out["timing"] = dict(block.timing.__dict__)
    out["flow_times"] = list(block.flow_times)
    return out


def reply_to_map(reply: Reply) -> dict:
    """The fields of a success reply (the server adds ``ok``, ``op`` and ``id``)."""
    if isinstance(reply, ServerInfo):
        return _info_to_map(reply)
    if isinstance(reply, Block):
        return _block_to_map(reply)
    if isinstance(reply, EndSessionReply):
        return _shallow(reply)
    raise TypeError(f"no map form for {type(reply).__name__}")


def _plain(r: dict, name: str) -> Any:
    value = r[name] if name not in _DEFAULTS else r.get(name, _DEFAULTS[name])
    return _CASTS[name](value) if name in _CASTS else value


def info_from_map(r: dict) -> ServerInfo:
    try:
        limits = r["limits"]
        return ServerInfo(
            **{name: _plain(r, name) for name in _INFO_PLAIN},
            **{name: tuple(r[wire]["shape"]) for name, wire in INFO_TENSOR_SPECS.items()},
            **{name: limits[name] for name in INFO_LIMITS},
            cameras={c["name"]: tuple(c["image"]["shape"]) for c in r["cameras"]},
            image_encodings=tuple(r["image_encodings"]),
        )
    except (KeyError, TypeError) as exc:
        raise invalid(f"malformed server info: {exc!r}") from None


def block_from_map(r: dict) -> Block:
    try:
        actions = r["actions"]
        if not isinstance(actions, np.ndarray):
            raise TypeError("actions is not an ndarray")
        t = r.get("timing") or {}
        scalars = tuple([r[n] if n not in _DEFAULTS else r.get(n, _DEFAULTS[n]) for n in BLOCK_SCALARS])
        timing = Timing(**{name: t[name] for name in _TIMING if name in t})
        return block_of(scalars, actions, timing, tuple(float(x) for x in r.get("flow_times") or ()))
    except (KeyError, TypeError, ValueError) as exc:
        raise invalid(f"malformed block reply: {exc!r}") from None


def end_reply_from_map(r: dict) -> EndSessionReply:
    try:
        return EndSessionReply(str(r["session_id"]), int(r["freed_bytes"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise invalid(f"malformed end_session reply: {exc!r}") from None


# ---------------------------------------------------------------- errors
def error_map(code: Code, message: str) -> dict:
    return {"ok": False, "error": {"code": code.value, "message": message}}


def error_from_map(reply: dict) -> PolicyError:
    err = reply.get("error") if isinstance(reply.get("error"), dict) else {}
    return PolicyError(
        str(err.get("code", Code.INTERNAL.value)), str(err.get("message", "malformed error reply"))
    )
