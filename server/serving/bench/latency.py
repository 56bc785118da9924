"""push_tactile round trips over gRPC and ZeroMQ next to a raw TCP echo of the same bytes."""

from __future__ import annotations

import socket
import struct
import time

import numpy as np

from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.tensors import to_proto
from tacforcing.server.serving.bench.clients import GrpcClient, ZmqClient
from tacforcing.server.serving.bench.procs import recv_exact


def percentiles(samples_us: list[float]) -> dict[str, float]:
    a = np.asarray(samples_us)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99))}


def push_payload(obs_tactile: np.ndarray) -> bytes:
    """The bytes of one PushTactile request: what the floor echoes."""
    req = pb.PushTactileRequest(session_id="0" * 32, sequence=12345, chunk_id=1)
    to_proto(obs_tactile, req.tactile)
    return req.SerializeToString()


def tcp_round_trips(port: int, payload: bytes, rounds: int) -> list[float]:
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    msg, out = struct.pack("!I", len(payload)) + payload, []
    for _ in range(rounds + 20):
        t0 = time.perf_counter()
        sock.sendall(msg)
        recv_exact(sock, len(msg))
        out.append((time.perf_counter() - t0) * 1e6)
    sock.close()
    return out[20:]


def push_round_trips(client: GrpcClient | ZmqClient, obs: dict, tactile: np.ndarray, rounds: int
                     ) -> tuple[list[float], list[float]]:
    """Full round trips, and round trips minus the server's model time (the serving overhead)."""
    full, overhead, seq = [], [], 1
    block = client.start(obs, tactile, seq, seed=0)
    while len(full) < rounds + 10:
        seq += 1
        if block.last_block:
            block = client.start(obs, tactile, seq, session_id=block.session_id, seed=0)
            continue
        t0 = time.perf_counter()
        block = client.push(block.session_id, seq, block.chunk_id, tactile)
        rtt = (time.perf_counter() - t0) * 1e6
        full.append(rtt)
        overhead.append(rtt - block.timing["compute_us"])
    client.end(block.session_id)
    return full[10:], overhead[10:]
