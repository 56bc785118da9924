"""Sessions that each need a block every 1/6 s: the p99 wait for the next block as sessions grow."""

from __future__ import annotations

import threading
import time

import numpy as np
import zmq

from tacforcing.client.zmq_transport import ZmqTransport
from tacforcing.server.benchmarks.serving.latency import TIMEOUT_S, start

BLOCK_HZ = 6.0


def _robot(
    address: str,
    ctx: zmq.Context,
    obs: dict,
    tactile: np.ndarray,
    phase: float,
    until: float,
    out: list[float],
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
            t0 = time.perf_counter()
            if block.last_block:
                block = start(client, obs, tactile, seq, session_id=block.session_id)
            else:
                block = client.push_tactile(block.session_id, seq, block.chunk_id, tactile, TIMEOUT_S)
            out.append((time.perf_counter() - t0) * 1e3)
            tick += period
        client.end_session(block.session_id, TIMEOUT_S)
    except Exception as exc:  # noqa: BLE001 - counted, reported
        errors.append(f"{type(exc).__name__}: {exc}")
    finally:
        client.close()


def run_level(address: str, sessions: int, seconds: float, obs: dict, tactile: np.ndarray) -> dict:
    """``sessions`` robots for ``seconds``, ticks spread evenly over the period."""
    ctx, latencies, errors = zmq.Context(), [], []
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
    a = np.asarray(latencies) if latencies else np.asarray([np.inf])
    return {
        "sessions": sessions,
        "blocks": len(latencies),
        "errors": len(errors),
        "p50_ms": float(np.percentile(a, 50)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
        "late_blocks": int((a > 1e3 / BLOCK_HZ).sum()),  # waited longer than one block period
        "expected_blocks": int(sessions * seconds * BLOCK_HZ),
    }


def repeated_level(
    address: str, sessions: int, seconds: float, obs: dict, tactile: np.ndarray, repeats: int
) -> dict:
    """``run_level`` ``repeats`` times; the level's figures are the medians of the repeats."""
    runs = [run_level(address, sessions, seconds, obs, tactile) for _ in range(max(1, repeats))]
    median = {k: float(np.median([r[k] for r in runs])) for k in ("p50_ms", "p99_ms", "blocks", "errors")}
    return {
        "sessions": sessions,
        "repeats": len(runs),
        **median,
        "p99_ms_runs": [r["p99_ms"] for r in runs],
        "expected_blocks": runs[0]["expected_blocks"],
    }


def capacity(
    address: str,
    obs: dict,
    tactile: np.ndarray,
    budget_ms: float,
    seconds: float,
    max_level: int,
    log,  # noqa: ANN001 - print-like
    repeats: int = 3,
) -> dict:
    """Grow the session count until the median p99 (over ``repeats`` runs of each level) exceeds
    the budget; the largest passing count is the capacity."""
    levels, best, n = [], 0, 1
    while n <= max_level:
        result = repeated_level(address, n, seconds, obs, tactile, repeats)
        ok = result["p99_ms"] <= budget_ms and result["errors"] == 0
        result["ok"] = ok
        levels.append(result)
        log(
            f"  {n:3d} sessions: p50 {result['p50_ms']:7.1f} ms  p99 {result['p99_ms']:7.1f} ms "
            f"(median of {result['repeats']})  blocks {result['blocks']:.0f}/{result['expected_blocks']}  "
            f"{'ok' if ok else 'over budget'}"
        )
        if not ok:
            break
        best = n
        n = n * 2 if n < 8 else n + max(4, n // 4)
    return {"max_sessions_under_budget": best, "levels": levels}
