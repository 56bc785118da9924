"""Success rates with 95 % Wilson intervals, failure causes and timing, as JSON and a markdown table."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (sane at 0 % and 100 %, unlike the normal one)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass
class EpisodeResult:
    task: str
    seed: int
    success: bool
    failure: str | None
    steps: int
    mean_stall_ms: float
    rtt_ms: list[float] = field(default_factory=list)
    holds: int = 0


def _percentile(values: Sequence[float], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q / 100 * len(ordered)))]


def summarise(results: Sequence[EpisodeResult]) -> dict[str, dict]:
    """Per task (and ``all``): n, success rate, 95 % interval, failure causes, stall, round trip."""
    by_task: dict[str, list[EpisodeResult]] = {}
    for r in results:
        by_task.setdefault(r.task, []).append(r)
    if len(by_task) > 1:
        by_task["all"] = list(results)
    out = {}
    for task, rs in by_task.items():
        wins = sum(r.success for r in rs)
        lo, hi = wilson_interval(wins, len(rs))
        rtts = [x for r in rs for x in r.rtt_ms]
        out[task] = {
            "episodes": len(rs),
            "successes": wins,
            "success_rate": wins / len(rs),
            "ci95": [lo, hi],
            "failures": dict(Counter(r.failure or "none" for r in rs if not r.success)),
            "mean_stall_ms": sum(r.mean_stall_ms for r in rs) / len(rs),
            "rtt_p50_ms": _percentile(rtts, 50),
            "rtt_p99_ms": _percentile(rtts, 99),
            "holds": sum(r.holds for r in rs),
        }
    return out


def markdown_table(summary: dict[str, dict], label: str) -> str:
    rows = [
        f"| {label} | task | success | 95 % CI | failures | mean stall ms | rtt p50 ms |",
        "|---|---|---|---|---|---|---|",
    ]
    for task, s in summary.items():
        fails = ", ".join(f"{k} {v}" for k, v in sorted(s["failures"].items())) or "—"
        rows.append(
            f"| | {task} | {100 * s['success_rate']:.0f} % ({s['successes']}/{s['episodes']}) | "
            f"{100 * s['ci95'][0]:.0f}–{100 * s['ci95'][1]:.0f} | {fails} | {s['mean_stall_ms']:.1f} | "
            f"{s['rtt_p50_ms']:.1f} |"
        )
    return "\n".join(rows)
