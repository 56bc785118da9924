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
    every = [ms for ms, _ in latencies]
    starts = [ms for ms, starting in latencies if starting]
    pushes = [ms for ms, starting in latencies if not starting]
    return {
        "sessions": sessions,
        "blocks": len(latencies),
        "errors": len(errors),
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


def _percentile(values: list[float], q: float) -> float | None:
    """None where a level had none of that kind (a short level may see no chunk start): JSON
    has no NaN."""
    return float(np.percentile(values, q)) if values else None


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def _median(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return float(np.median(present)) if present else None


def _median_level(runs: list[dict]) -> dict:
    """One level's figures: the medians of its runs, and every run's p99."""
    keys = ("p50_ms", "p99_ms", "push_p99_ms", "start_p50_ms", "start_p99_ms", "blocks", "errors")
    return {
        "sessions": runs[0]["sessions"],
        "repeats": len(runs),
        **{k: _median([r[k] for r in runs]) for k in keys},
        "p99_ms_runs": [r["p99_ms"] for r in runs],
        "expected_blocks": runs[0]["expected_blocks"],
        "seconds": runs[0].get("seconds"),
    }


def _next_level(n: int) -> int:
    """1, 2, 4, then steps of 2 to 32 (where the capacities of this CPU lie: a gap from 4 to 8 made
    a capacity of 6 or 7 read as 4), 4 to 48, then 8."""
    return n * 2 if n < 4 else n + (2 if n < 32 else 4 if n < 48 else 8)


def level_seconds(sessions: int, seconds: float, samples: int) -> float:
    """How long one run of a level lasts: ``seconds``, or longer where that would give fewer than
    ``samples`` replies. A p99 of 30 replies (one session for 5 s) is their largest: one hiccup of
    a shared machine set a level's figure; of 100 replies it takes two."""
    return max(seconds, samples / (sessions * BLOCK_HZ))


def capacity_side_by_side(
    addresses: dict[str, str],
    obs: dict,
    tactile: np.ndarray,
    budgets_ms: tuple[float, ...],
    seconds: float,
    max_level: int,
    log,  # noqa: ANN001 - print-like
    repeats: int = 3,
    samples: int = 0,
) -> dict[str, dict]:
    """Sessions at 6 Hz against each server of ``addresses`` (name -> ZeroMQ address), levels of
    1, 2, 4, 6, 8, 10, … sessions (:func:`_next_level`). Every level runs ``repeats`` times per server, the servers taking
    turns (so a drift of the machine's speed falls on all of them alike); a level's p99 is the
    median of its runs. A server leaves the search after its first level over the largest budget
    (or with errors). Its capacity under a budget is the largest level below which every level
    kept its median p99 within that budget and had no errors. Each run lasts ``seconds``, longer at
    the small levels so that it collects ``samples`` replies (:func:`level_seconds`)."""
    levels: dict[str, list[dict]] = {name: [] for name in addresses}
    active, n, top = list(addresses), 1, max(budgets_ms)
    while active and n <= max_level:
        runs: dict[str, list[dict]] = {name: [] for name in active}
        run_seconds = level_seconds(n, seconds, samples)
        for _ in range(max(1, repeats)):
            for name in active:
                runs[name].append(run_level(addresses[name], n, run_seconds, obs, tactile))
        for name in list(active):
            level = _median_level(runs[name])
            levels[name].append(level)
            log(
                f"  {n:3d} sessions, {name:>12}: p50 {_ms(level['p50_ms']):>6}  p99 {_ms(level['p99_ms']):>6} ms "
                f"(pushes {_ms(level['push_p99_ms'])}, starts {_ms(level['start_p99_ms'])}; median of "
                f"{level['repeats']})  blocks {level['blocks']:.0f}/{level['expected_blocks']}"
            )
            if not _within(level, top):
                active.remove(name)
        n = _next_level(n)
    return {
        name: {
            "levels": found,
            "max_sessions_by_budget": {f"{b:g}": _capacity_under(found, b) for b in budgets_ms},
        }
        for name, found in levels.items()
    }


def _capacity_under(levels: list[dict], budget_ms: float) -> int:
    best = 0
    for level in levels:
        if not _within(level, budget_ms):
            break
        best = level["sessions"]
    return best


def _within(level: dict, budget_ms: float) -> bool:
    """A level passes a budget: replies came, without errors, their median p99 within it."""
    return level["p99_ms"] is not None and level["p99_ms"] <= budget_ms and not level["errors"]
