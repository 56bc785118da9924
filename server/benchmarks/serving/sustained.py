"""Sessions that each need a block every 1/6 s: the p99 wait for the next block as sessions grow."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np
import zmq

from tacforcing.client.zmq_transport import ZmqTransport
from tacforcing.server.benchmarks.serving.cpu_time import CpuMeter
from tacforcing.server.benchmarks.serving.latency import TIMEOUT_S, start

BLOCK_HZ = 6.0


def _robot(
    address: str,
    ctx: zmq.Context,
    obs: dict,
    tactile: np.ndarray,
    phase: float,
    until: float,
    out: list[tuple[float, bool]],
    errors: list[str],
    start_gate: threading.Barrier,
) -> None:
    client = ZmqTransport(address, context=ctx)
    try:
        start_gate.wait()
        block, seq, period = start(client, obs, tactile, 1), 1, 1.0 / BLOCK_HZ
        tick = time.perf_counter() + phase
        while tick < until:
            time.sleep(max(0.0, tick - time.perf_counter()))
            seq += 1
            t0, starting = time.perf_counter(), block.last_block
            if starting:
                block = start(client, obs, tactile, seq, session_id=block.session_id)
            else:
                block = client.push_tactile(block.session_id, seq, block.chunk_id, tactile, TIMEOUT_S)
            out.append(((time.perf_counter() - t0) * 1e3, starting))
            tick += period
        client.end_session(block.session_id, TIMEOUT_S)
    except Exception as exc:  # noqa: BLE001 - counted, reported
        errors.append(f"{type(exc).__name__}: {exc}")
    finally:
        client.close()


def run_level(
    address: str,
    sessions: int,
    seconds: float,
    obs: dict,
    tactile: np.ndarray,
    server_pid: int | None = None,
    batch_counts: Callable[[], tuple[int, int]] | None = None,
) -> dict:
    """``sessions`` robots for ``seconds``, ticks spread evenly over the period; with
    ``server_pid``, also the CPU time the server process and this one used per reply; with
    ``batch_counts`` (the server batcher's model calls and the requests they served so far), the
    mean sessions per model call over the level."""
    meter = CpuMeter(server_pid)
    counts_before = batch_counts() if batch_counts is not None else None
    latencies: list[tuple[float, bool]] = []
    errors = _drive(address, sessions, seconds, obs, tactile, latencies)
    client_cpu_s, server_cpu_s = meter.read()
    counts_after = batch_counts() if batch_counts is not None else None
    return {
        **_latency_figures(sessions, seconds, latencies),
        "errors": len(errors),
        # the whole level, its warm-up and chunk starts included; the robots' side is this process
        "server_cpu_ms_per_reply": _per_reply(server_cpu_s, len(latencies)),
        "client_cpu_ms_per_reply": _per_reply(client_cpu_s, len(latencies)),
        "mean_batch": _mean_batch(counts_before, counts_after),
    }


def _drive(
    address: str, sessions: int, seconds: float, obs: dict, tactile: np.ndarray, latencies: list
) -> list[str]:
    """The robots of one level, each on its thread, their ticks spread evenly over the period;
    their (ms, starting) round trips go to ``latencies``; the errors they met are returned."""
    ctx, errors = zmq.Context(), []
    gate = threading.Barrier(sessions + 1)
    warmup = min(1.0, max(0.3, seconds))  # for every robot to start its first chunk
    until = time.perf_counter() + warmup + seconds
    threads = [
        threading.Thread(
            target=_robot,
            args=(
                address,
                ctx,
                obs,
                tactile,
                warmup + i / (sessions * BLOCK_HZ),
                until,
                latencies,
                errors,
                gate,
            ),
            daemon=True,
        )
        for i in range(sessions)
    ]
    for t in threads:
        t.start()
    gate.wait()
    for t in threads:
        t.join(timeout=seconds + 30)
    ctx.term()
    return errors


def _latency_figures(sessions: int, seconds: float, latencies: list[tuple[float, bool]]) -> dict:
    every = [ms for ms, _ in latencies]
    starts = [ms for ms, starting in latencies if starting]
    pushes = [ms for ms, starting in latencies if not starting]
    return {
        "sessions": sessions,
        "blocks": len(latencies),
        "p50_ms": _percentile(every, 50),
        "p99_ms": _percentile(every, 99),  # None: no reply at all, over any budget
        "max_ms": _percentile(every, 100),
        "push_p99_ms": _percentile(pushes, 99),
        "start_p50_ms": _percentile(starts, 50),
        "start_p99_ms": _percentile(starts, 99),
        "late_blocks": sum(ms > 1e3 / BLOCK_HZ for ms in every),  # waited longer than one block period
        "expected_blocks": int(sessions * seconds * BLOCK_HZ),
        "seconds": seconds,
    }


def _mean_batch(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    """Requests per model call between two (calls, jobs) counts (None: not counted, or no call)."""
    if before is None or after is None or after[0] == before[0]:
        return None
    return (after[1] - before[1]) / (after[0] - before[0])


def _per_reply(cpu_s: float | None, replies: int) -> float | None:
    return None if cpu_s is None or not replies else cpu_s * 1e3 / replies


def _percentile(values: list[float], q: float) -> float | None:
    """None where a level had none of that kind (a short level may see no chunk start): JSON
    has no NaN."""
    return float(np.percentile(values, q)) if values else None
