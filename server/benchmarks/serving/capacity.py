"""The capacity search of `bench serve`: how many sessions at 6 Hz each server holds within a p99
budget, the servers taking turns at every level of every pass.

Repeats are whole passes over the levels, minutes apart, not runs back to back: a slow half minute
of a shared machine (steal time, another tenant) then spoils one pass's run of a level, and the median
over passes drops it; back to back, it spoiled every repeat of the level it fell on, and the
longest-passing-prefix rule ended a capacity there."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from tacforcing.server.benchmarks.serving import sustained

_MEDIAN_KEYS = (
    "p50_ms",
    "push_p99_ms",
    "start_p50_ms",
    "start_p99_ms",
    "blocks",
    "errors",
    "server_cpu_ms_per_reply",
    "client_cpu_ms_per_reply",
    "mean_batch",
)


def next_level(n: int) -> int:
    """1, 2, 4, then steps of 2 to 32 (where the capacities of this CPU lie: a gap from 4 to 8 made
    a capacity of 6 or 7 read as 4), 4 to 48, then 8."""
    return n * 2 if n < 4 else n + (2 if n < 32 else 4 if n < 48 else 8)


def level_seconds(sessions: int, seconds: float, samples: int) -> float:
    """How long one run of a level lasts: ``seconds``, or longer where that would give fewer than
    ``samples`` replies. A p99 of 30 replies (one session for 5 s) is their largest: one hiccup of
    a shared machine set a level's figure; of 100 replies it takes two."""
    return max(seconds, samples / (sessions * sustained.BLOCK_HZ))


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
    pids: dict[str, int] | None = None,
    batch_counts: dict[str, Callable[[], tuple[int, int]]] | None = None,
) -> dict[str, dict]:
    """Sessions at 6 Hz against each server of ``addresses`` (name -> ZeroMQ address), levels of
    1, 2, 4, 6, 8, 10, … sessions (:func:`next_level`), in ``repeats`` passes. In a pass the servers
    take turns at each level (so a drift of the machine's speed falls on all of them alike) and a
    server leaves the pass after its first level over the largest budget (or with errors). A
    level's p99 is the median over the passes, a pass that left before it counting as over every
    budget. A server's capacity under a budget is the largest level below which every level kept
    that median within it, without errors. Each run lasts ``seconds``, longer at small levels so
    that it collects ``samples`` replies (:func:`level_seconds`). ``pids`` (name -> the server's
    process id) adds each level's CPU milliseconds per reply, of the server and of this process;
    ``batch_counts`` (name -> the server batcher's (model calls, requests) so far) its mean sessions
    per model call (``mean_batch``)."""
    top, passes = max(budgets_ms), max(1, repeats)
    runs: dict[str, dict[int, list[dict]]] = {name: {} for name in addresses}

    def run_at(name: str, n: int) -> dict:
        pid, counts = (pids or {}).get(name), (batch_counts or {}).get(name)
        return sustained.run_level(
            addresses[name], n, level_seconds(n, seconds, samples), obs, tactile, pid, counts
        )

    for k in range(passes):
        active, n = list(addresses), 1
        while active and n <= max_level:
            for name in list(active):
                run = run_at(name, n)
                runs[name].setdefault(n, []).append(run)
                log(f"  pass {k + 1}/{passes} {n:3d} sessions, {name:>12}: {_level_line(run)}")
                if not _within(run, top):
                    active.remove(name)
            n = next_level(n)
    return _capacities(runs, passes, budgets_ms, log)


def _level_line(run: dict) -> str:
    return (
        f"p50 {_ms(run['p50_ms']):>6}  p99 {_ms(run['p99_ms']):>6} ms (pushes {_ms(run['push_p99_ms'])}, "
        f"starts {_ms(run['start_p99_ms'])})  blocks {run['blocks']}/{run['expected_blocks']}  CPU ms "
        f"per reply: server {_ms(run.get('server_cpu_ms_per_reply'))}, robots "
        f"{_ms(run.get('client_cpu_ms_per_reply'))}; sessions per model call {_ms(run.get('mean_batch'))}"
    )


def _capacities(
    runs: dict[str, dict[int, list[dict]]], passes: int, budgets_ms: tuple[float, ...], log
) -> dict:  # noqa: ANN001
    """Each server's levels (medians over the passes) and its capacity under each budget."""
    found = {
        name: [_median_level(lv, passes) for _, lv in sorted(by_level.items())]
        for name, by_level in runs.items()
    }
    for name, levels in found.items():
        log(
            f"  {name}: "
            + ", ".join(f"{lv['sessions']}: {_ms(lv['p99_ms'])}" for lv in levels)
            + " ms (median p99s)"
        )
    return {
        name: {
            "levels": levels,
            "max_sessions_by_budget": {f"{b:g}": _capacity_under(levels, b) for b in budgets_ms},
        }
        for name, levels in found.items()
    }


def _median_level(runs: list[dict], passes: int) -> dict:
    """One level's figures over the passes: its p99 the median with every pass that did not reach
    it as over budget (None where that median is), the rest the medians of the runs it had."""
    p99s = [r["p99_ms"] if r["p99_ms"] is not None else math.inf for r in runs]
    p99 = float(np.median(p99s + [math.inf] * (passes - len(runs))))
    return {
        "sessions": runs[0]["sessions"],
        "repeats": len(runs),
        "p99_ms": p99 if math.isfinite(p99) else None,
        **{key: _median([r.get(key) for r in runs]) for key in _MEDIAN_KEYS},
        "p99_ms_runs": [r["p99_ms"] for r in runs],
        "expected_blocks": runs[0]["expected_blocks"],
        "seconds": runs[0].get("seconds"),
    }


def _median(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return float(np.median(present)) if present else None


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def _capacity_under(levels: list[dict], budget_ms: float) -> int:
    best = 0
    for level in levels:
        if not _within(level, budget_ms):
            break
        best = level["sessions"]
    return best


def _within(level: dict, budget_ms: float) -> bool:
    """A level (or one run of it) passes a budget: replies came, without errors, p99 within it."""
    return level["p99_ms"] is not None and level["p99_ms"] <= budget_ms and not level["errors"]
