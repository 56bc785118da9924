"""Minimal loopback clients of both transports, one interface (for the benchmark and the tests).

Not the robot client (that lives in client/); just enough to drive the wire protocol and read
replies and error codes the same way over gRPC and ZeroMQ.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import grpc
import numpy as np
import zmq

from tacforcing.client.protocol import msgpack_codec
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
from tacforcing.client.protocol.tensors import from_proto, to_proto


class WireError(Exception):
    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code, self.message = code, message


@dataclass
class Block:
    session_id: str
    sequence: int
    chunk_id: int
    block_index: int
    first_step: int
    actions: np.ndarray
    last_block: bool
    seed: int
    replayed: bool
    timing: dict = field(default_factory=dict)


class GrpcClient:
    def __init__(self, address: str, token: str | None = None, timeout_s: float = 10.0,
                 channel: grpc.Channel | None = None) -> None:
        self.channel = channel or grpc.insecure_channel(address)
        self.stub = pb_grpc.PolicyServiceStub(self.channel)
        self.metadata = (("authorization", f"Bearer {token}"),) if token else None
        self.timeout_s = timeout_s

    def _call(self, method: str, request: object) -> object:
        try:
            return getattr(self.stub, method)(request, timeout=self.timeout_s, metadata=self.metadata)
        except grpc.RpcError as exc:
            raise WireError(exc.code().name, exc.details() or "") from None

    def info(self) -> pb.ServerInfo:
        return self._call("GetServerInfo", pb.GetServerInfoRequest())

    def start_raw(self, request: pb.StartChunkRequest) -> Block:
        return _block(self._call("StartChunk", request))

    def start(self, obs: dict, tactile: np.ndarray | None, sequence: int, session_id: str = "",
              seed: int | None = None) -> Block:
        req = pb.StartChunkRequest(session_id=session_id, sequence=sequence, instruction=obs["instruction"], seed=seed)
        for cam, image in obs["images"].items():
            to_proto(image, req.images[cam])
        to_proto(obs["proprio"], req.proprio)
        if tactile is not None:
            to_proto(tactile, req.tactile)
        return self.start_raw(req)

    def push(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None) -> Block:
        req = pb.PushTactileRequest(session_id=session_id, sequence=sequence, chunk_id=chunk_id)
        if tactile is not None:
            to_proto(tactile, req.tactile)
        return _block(self._call("PushTactile", req))

    def end(self, session_id: str) -> int:
        return self._call("EndSession", pb.EndSessionRequest(session_id=session_id)).freed_bytes

    def close(self) -> None:
        self.channel.close()


def _block(msg: pb.BlockReply) -> Block:
    t = msg.timing
    return Block(msg.session_id, msg.sequence, msg.chunk_id, msg.block_index, msg.first_step,
                 np.asarray(from_proto(msg.actions)), msg.last_block, msg.seed, msg.replayed,
                 {"queue_us": t.queue_us, "compute_us": t.compute_us, "total_us": t.total_us,
                  "batch_size": t.batch_size})


class ZmqClient:
    """A DEALER socket; one request in flight at a time (replies are matched by ``id``)."""

    def __init__(self, address: str, token: str | None = None, timeout_s: float = 10.0,
                 context: zmq.Context | None = None) -> None:
        self.ctx = context or zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.DEALER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.connect(address)
        self.token, self.timeout_ms = token, int(timeout_s * 1000)
        self._ids = itertools.count(1)

    def send_bytes(self, payload: bytes) -> dict:
        self.sock.send(payload)
        if not self.sock.poll(self.timeout_ms):
            raise WireError("DEADLINE_EXCEEDED", "no reply")
        return msgpack_codec.unpackb(self.sock.recv())

    def request(self, op: str, **fields: object) -> dict:
        msg = {"op": op, "id": next(self._ids), **fields}
        if self.token:
            msg["token"] = self.token
        reply = self.send_bytes(msgpack_codec.packb(msg))
        if not reply.get("ok"):
            raise WireError(reply["error"]["code"], reply["error"]["message"])
        return reply

    def info(self) -> dict:
        return self.request("get_server_info")

    def start(self, obs: dict, tactile: np.ndarray | None, sequence: int, session_id: str = "",
              seed: int | None = None) -> Block:
        return _zblock(self.request("start_chunk", session_id=session_id, sequence=sequence, images=obs["images"],
                                    proprio=obs["proprio"], instruction=obs["instruction"], tactile=tactile,
                                    seed=seed))

    def push(self, session_id: str, sequence: int, chunk_id: int, tactile: np.ndarray | None) -> Block:
        return _zblock(self.request("push_tactile", session_id=session_id, sequence=sequence, chunk_id=chunk_id,
                                    tactile=tactile))

    def end(self, session_id: str) -> int:
        return self.request("end_session", session_id=session_id)["freed_bytes"]

    def close(self) -> None:
        self.sock.close(linger=0)


def _zblock(r: dict) -> Block:
    return Block(r["session_id"], r["sequence"], r["chunk_id"], r["block_index"], r["first_step"],
                 np.asarray(r["actions"]), r["last_block"], r["seed"], r["replayed"], r["timing"])
