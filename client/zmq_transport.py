"""ZeroMQ transport: a DEALER socket speaking msgpack maps (protos/ZMQ_SPEC.md), optional token and CURVE.

One request in flight; replies are matched by ``id``. After a timeout the socket is thrown away and
a fresh one connected (the "lazy pirate" pattern), so a late reply can never be read as the answer
to a later request.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zmq

from tacforcing.client.api import (
    DEADLINE_EXCEEDED,
    INTERNAL,
    Block,
    PolicyError,
    ServerInfo,
    StartRequest,
    Timing,
)
from tacforcing.client.protocol import msgpack_codec
from tacforcing.client.protocol.tensors import Jpeg


@dataclass(frozen=True)
class ZmqSecurity:
    """``token`` travels in each request; CURVE needs the server's public-key certificate file and
    this client's secret-key certificate file (``zmq.auth.create_certificates`` makes both)."""

    token: str | None = None
    curve_server_cert: Path | None = None
    curve_client_cert: Path | None = None


class ZmqTransport:
    """A :class:`~tacforcing.client.api.PolicyTransport` over ZeroMQ (``address`` = ``tcp://host:port``)."""

    def __init__(self, address: str, security: ZmqSecurity | None = None, max_message_bytes: int = 4 << 20,
                 context: zmq.Context | None = None) -> None:
        self.address = address if "://" in address else f"tcp://{address}"
        self._sec = security or ZmqSecurity()
        self._ctx = context or zmq.Context.instance()
        self._max_bytes = max_message_bytes
        self._ids = itertools.count(1)
        self._sock: zmq.Socket | None = None

    def _socket(self) -> zmq.Socket:
        if self._sock is None:
            sock = self._ctx.socket(zmq.DEALER)
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.RECONNECT_IVL, 50)
            sock.setsockopt(zmq.RECONNECT_IVL_MAX, 500)
            if self._sec.curve_server_cert is not None:
                from zmq.auth import load_certificate  # pyzmq's own helper, only needed with CURVE

                server_public, _ = load_certificate(str(self._sec.curve_server_cert))
                public, secret = load_certificate(str(self._sec.curve_client_cert))
                sock.curve_serverkey, sock.curve_publickey, sock.curve_secretkey = server_public, public, secret
            sock.connect(self.address)
            self._sock = sock
        return self._sock

    def _reset(self) -> None:
        if self._sock is not None:
            self._sock.close(linger=0)
            self._sock = None

    def request(self, op: str, timeout_s: float, **fields: Any) -> dict:
        """Send one request map and wait for its reply (or raise :class:`PolicyError`)."""
        rid = next(self._ids)
        msg = {"op": op, "id": rid, "timeout_ms": max(1, int(timeout_s * 1000)), **fields}
        if self._sec.token:
            msg["token"] = self._sec.token
        sock, deadline = self._socket(), time.monotonic() + timeout_s
        sock.send(msgpack_codec.packb(msg))
        while (left := deadline - time.monotonic()) > 0:
            if not sock.poll(int(left * 1000) + 1):
                break
            try:
                reply = msgpack_codec.unpackb(sock.recv(), max_bytes=4 * self._max_bytes)
            except msgpack_codec.CodecError as exc:
                raise PolicyError(INTERNAL, f"undecodable reply: {exc}") from None
            if isinstance(reply, dict) and reply.get("id") == rid:
                return _checked(reply)
        self._reset()
        raise PolicyError(DEADLINE_EXCEEDED, f"no reply from {self.address} within {timeout_s:.3g} s")

    def server_info(self, timeout_s: float) -> ServerInfo:
        return info_from_map(self.request("get_server_info", timeout_s))

    def start_chunk(self, request: StartRequest, timeout_s: float) -> Block:
        images = {cam: _image(img) for cam, img in request.images.items()}
        fields = {"session_id": request.session_id, "sequence": request.sequence, "images": images,
                  "proprio": np.asarray(request.proprio, np.float32), "instruction": request.instruction,
                  "tactile": None if request.tactile is None else np.asarray(request.tactile, np.float32),
                  "seed": request.seed}
        return block_from_map(self.request("start_chunk", timeout_s, **fields))

    def push_tactile(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None,
                     timeout_s: float) -> Block:
        tactile = None if tactile is None else np.asarray(tactile, np.float32)
        return block_from_map(self.request("push_tactile", timeout_s, session_id=session_id, sequence=sequence,
                                           chunk_id=chunk_id, tactile=tactile))

    def end_session(self, session_id: str, timeout_s: float) -> int:
        return int(self.request("end_session", timeout_s, session_id=session_id)["freed_bytes"])

    def close(self) -> None:
        self._reset()


def _image(image: np.ndarray | Jpeg) -> Any:
    if isinstance(image, Jpeg):
        return {"dtype": "uint8", "shape": list(image.shape), "data": image.data, "encoding": "jpeg"}
    return np.ascontiguousarray(image, np.uint8)


def _checked(reply: dict) -> dict:
    if reply.get("ok"):
        return reply
    err = reply.get("error") if isinstance(reply.get("error"), dict) else {}
    raise PolicyError(str(err.get("code", INTERNAL)), str(err.get("message", "malformed error reply")))


def info_from_map(r: dict) -> ServerInfo:
    try:
        lim = r["limits"]
        return ServerInfo(
            protocol_version=r["protocol_version"], model_id=r["model_id"], mode=r["mode"], horizon=r["horizon"],
            num_blocks=r["num_blocks"], block_size=r["block_size"], steps_per_block=r["steps_per_block"],
            action_dim=r["action_dim"], control_hz=float(r["control_hz"]),
            cameras={c["name"]: tuple(c["image"]["shape"]) for c in r["cameras"]},
            proprio_shape=tuple(r["proprio"]["shape"]), tactile_shape=tuple(r["tactile"]["shape"]),
            tactile_on_start=r["tactile_on_start"], tactile_on_push=r["tactile_on_push"],
            image_encodings=tuple(r["image_encodings"]), max_message_bytes=lim["max_message_bytes"],
            max_sessions=lim["max_sessions"], session_ttl_s=lim["session_ttl_s"],
            max_session_age_s=lim["max_session_age_s"], max_instruction_bytes=lim["max_instruction_bytes"],
            device=r.get("device", ""), active_sessions=r.get("active_sessions", 0),
            schedule_window=r.get("schedule_window", 0),
        )
    except (KeyError, TypeError) as exc:
        raise PolicyError(INTERNAL, f"malformed server info: {exc!r}") from None


def block_from_map(r: dict) -> Block:
    try:
        actions = r["actions"]
        if not isinstance(actions, np.ndarray):
            raise TypeError("actions is not an ndarray")
        t = r.get("timing") or {}
        timing = Timing(t.get("queue_us", 0), t.get("compute_us", 0), t.get("total_us", 0), t.get("batch_size", 0))
        return Block(r["session_id"], r["sequence"], r["chunk_id"], r["block_index"], r["first_step"], actions,
                     r["last_block"], r["seed"], r.get("replayed", False), timing)
    except (KeyError, TypeError) as exc:
        raise PolicyError(INTERNAL, f"malformed block reply: {exc!r}") from None
