"""Bare echo servers of each transport, and their clients: the floors our serving paths are judged
against, for the same payload, in the same run.

One child process serves all of them (only one is exercised at a time): raw TCP (length-prefixed
bytes), pyzmq ROUTER with our msgpack codec (decode, encode back), grpcio unary and bidirectional
stream (parse the PushTactileRequest, serialize it back).
"""

from __future__ import annotations

import queue
import socket
import struct
import threading
import time
from collections.abc import Callable
from concurrent import futures
from multiprocessing.connection import Connection

import grpc
import zmq

from tacforcing.client.protocol import msgpack_codec
from tacforcing.client.protocol import policy_pb2 as pb

UNARY = "/bench.Echo/Unary"
STREAM = "/bench.Echo/Stream"
WARMUP = 20


def recv_exact(sock: socket.socket, n: int) -> bytes | None:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            return None
        buf += chunk
    return bytes(buf)


# ---------------------------------------------------------------- servers (child process)
def _tcp_peer(peer: socket.socket) -> None:
    peer.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    while (head := recv_exact(peer, 4)) is not None:
        body = recv_exact(peer, struct.unpack("!I", head)[0])
        peer.sendall(head + (body or b""))


def _tcp_server() -> int:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)

    def accept() -> None:
        while True:
            peer, _ = srv.accept()
            threading.Thread(target=_tcp_peer, args=(peer,), daemon=True).start()

    threading.Thread(target=accept, daemon=True).start()
    return srv.getsockname()[1]


def _zmq_server() -> int:
    sock = zmq.Context.instance().socket(zmq.ROUTER)
    port = sock.bind_to_random_port("tcp://127.0.0.1")

    def loop() -> None:
        while True:
            *envelope, payload = sock.recv_multipart()
            sock.send_multipart([*envelope, msgpack_codec.packb(msgpack_codec.unpackb(payload))])

    threading.Thread(target=loop, daemon=True).start()
    return port


def _grpc_server() -> tuple[grpc.Server, int]:
    def unary(request: pb.PushTactileRequest, context: grpc.ServicerContext) -> pb.PushTactileRequest:
        return request

    def stream(requests, context):  # noqa: ANN001, ANN202
        yield from requests

    ser, de = (lambda m: m.SerializeToString()), pb.PushTactileRequest.FromString
    handlers = {
        "Unary": grpc.unary_unary_rpc_method_handler(unary, request_deserializer=de, response_serializer=ser),
        "Stream": grpc.stream_stream_rpc_method_handler(
            stream, request_deserializer=de, response_serializer=ser
        ),
    }
    server = grpc.server(futures.ThreadPoolExecutor(8))
    server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler("bench.Echo", handlers),))
    port = server.add_insecure_port("127.0.0.1:0")
    server.start()
    return server, port


def echo_main(conn: Connection) -> None:
    server, grpc_port = _grpc_server()
    conn.send({"tcp": _tcp_server(), "zmq": _zmq_server(), "grpc": grpc_port})
    conn.recv()  # any message: stop
    server.stop(0)
    conn.send("stopped")


# ---------------------------------------------------------------- clients
def _timed(rounds: int, one: Callable[[], object]) -> list[float]:
    out = []
    for _ in range(rounds + WARMUP):
        t0 = time.perf_counter()
        one()
        out.append((time.perf_counter() - t0) * 1e6)
    return out[WARMUP:]


def tcp_round_trips(port: int, payload: bytes, rounds: int) -> list[float]:
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    msg = struct.pack("!I", len(payload)) + payload
    try:
        return _timed(rounds, lambda: (sock.sendall(msg), recv_exact(sock, len(msg))))
    finally:
        sock.close()


def zmq_round_trips(port: int, request: dict, rounds: int) -> list[float]:
    sock = zmq.Context.instance().socket(zmq.DEALER)
    sock.connect(f"tcp://127.0.0.1:{port}")

    def one() -> object:
        sock.send(msgpack_codec.packb(request))
        return msgpack_codec.unpackb(sock.recv())

    try:
        return _timed(rounds, one)
    finally:
        sock.close(linger=0)


def _echo_method(channel: grpc.Channel, kind: str, path: str) -> Callable:
    """``channel.unary_unary`` or ``channel.stream_stream`` for ``path``, PushTactileRequest both ways."""
    return getattr(channel, kind)(
        path,
        request_serializer=lambda m: m.SerializeToString(),
        response_deserializer=pb.PushTactileRequest.FromString,
    )


def grpc_unary_round_trips(port: int, request: pb.PushTactileRequest, rounds: int) -> list[float]:
    channel = grpc.insecure_channel(f"127.0.0.1:{port}")
    call = _echo_method(channel, "unary_unary", UNARY)
    try:
        return _timed(rounds, lambda: call(request, timeout=10))
    finally:
        channel.close()


def grpc_stream_round_trips(port: int, request: pb.PushTactileRequest, rounds: int) -> list[float]:
    channel = grpc.insecure_channel(f"127.0.0.1:{port}")
    call = _echo_method(channel, "stream_stream", STREAM)
    requests: queue.SimpleQueue = queue.SimpleQueue()
    replies = call(iter(requests.get, None))

    def one() -> object:
        requests.put(request)
        return next(replies)

    try:
        return _timed(rounds, one)
    finally:
        requests.put(None)
        replies.cancel()
        channel.close()
