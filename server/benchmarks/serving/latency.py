"""push_tactile round trips over the robot client's transports, with and without idle sessions open."""

from __future__ import annotations

import time

import numpy as np

from tacforcing.client.api import PolicyTransport, StartRequest
from tacforcing.client.protocol import msgpack_codec, proto_codec
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol.messages import PushTactile


def percentiles(samples_us: list[float]) -> dict[str, float]:
    a = np.asarray(samples_us)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99))}


def p50(samples_us: list[float]) -> float:
    return percentiles(samples_us)["p50"]


def push_message(tactile: np.ndarray) -> PushTactile:
    """The benchmark's PushTactile: what every floor echoes and every path sends."""
    return PushTactile("0" * 32, 12345, 1, tactile)


def push_proto(tactile: np.ndarray) -> pb.PushTactileRequest:
    return proto_codec.push_to_proto(push_message(tactile))


def push_map(tactile: np.ndarray) -> dict:
    """The ZeroMQ request map of the push, as the robot client sends it."""
    op, fields = msgpack_codec.request_to_map(push_message(tactile))
    return {"op": op, "id": 1, **fields}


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


def open_idle(client: PolicyTransport, obs: dict, tactile: np.ndarray, n: int) -> list[str]:
    """``n`` sessions that start a chunk and then send nothing."""
    return [start(client, obs, tactile, 1, seed=i).session_id for i in range(n)]


def end_all(client: PolicyTransport, session_ids: list[str]) -> None:
    for session_id in session_ids:
        client.end_session(session_id, TIMEOUT_S)
