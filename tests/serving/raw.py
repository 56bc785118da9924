"""Raw stubs for the tests that must put malformed bytes on the wire (everything else uses the
robot client's transports through :class:`tests.serving.helpers.Wire`)."""

from __future__ import annotations

import grpc
import zmq

from tacforcing.client.protocol import msgpack_codec
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc


def zmq_exchange(address: str, payload: bytes, timeout_ms: int = 10_000) -> dict:
    """Send one frame as it is on a fresh DEALER socket; the decoded reply map."""
    sock = zmq.Context.instance().socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    sock.connect(address)
    try:
        sock.send(payload)
        assert sock.poll(timeout_ms), "no reply"
        return msgpack_codec.unpackb(sock.recv())
    finally:
        sock.close(linger=0)


def grpc_start(address: str, request: pb.StartChunkRequest) -> str:
    """Send a hand-built StartChunkRequest; the status code name ("OK" when it was accepted)."""
    with grpc.insecure_channel(address) as channel:
        try:
            pb_grpc.PolicyServiceStub(channel).StartChunk(request, timeout=10)
        except grpc.RpcError as exc:
            return exc.code().name
    return "OK"
