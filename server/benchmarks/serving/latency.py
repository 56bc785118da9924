"""push_tactile round trips over gRPC and ZeroMQ next to a raw TCP echo of the same bytes."""

from __future__ import annotations

import socket
import struct
import time

import numpy as np

from tacforcing.client.api import PolicyTransport, StartRequest
from tacforcing.client.protocol import proto_codec
from tacforcing.client.protocol.messages import PushTactile
from tacforcing.server.benchmarks.serving.procs import recv_exact


def percentiles(samples_us: list[float]) -> dict[str, float]:
    a = np.asarray(samples_us)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99))}


def push_payload(obs_tactile: np.ndarray) -> bytes:
    """The bytes of one PushTactile request: what the floor echoes."""
    return proto_codec.push_to_proto(PushTactile("0" * 32, 12345, 1, obs_tactile)).SerializeToString()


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


TIMEOUT_S = 10.0


def start(
    client: PolicyTransport,
    obs: dict,
    tactile: np.ndarray,
    sequence: int,
    session_id: str = "",
    seed: int = 0,
):  # noqa: ANN201 - a Block
    """StartChunk of the benchmark's fixed observation over the robot client's transport."""
    request = StartRequest(
        session_id, sequence, obs["images"], obs["proprio"], obs["instruction"], tactile, seed
    )
    return client.start_chunk(request, TIMEOUT_S)


def push_round_trips(
    client: PolicyTransport, obs: dict, tactile: np.ndarray, rounds: int
) -> tuple[list[float], list[float]]:
    """Full round trips, and round trips minus the server's model time (the serving overhead)."""
    full, overhead, seq = [], [], 1
    block = start(client, obs, tactile, seq)
    while len(full) < rounds + 10:
        seq += 1
        if block.last_block:
            block = start(client, obs, tactile, seq, session_id=block.session_id)
            continue
        t0 = time.perf_counter()
        block = client.push_tactile(block.session_id, seq, block.chunk_id, tactile, TIMEOUT_S)
        rtt = (time.perf_counter() - t0) * 1e6
        full.append(rtt)
        overhead.append(rtt - block.timing.compute_us)
    client.end_session(block.session_id, TIMEOUT_S)
    return full[10:], overhead[10:]
