"""What one episode of the control loop did: outcome, stalls, round trips, faults (all counted)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np


def latency_summary(values: list[float], scale: float = 1e3) -> dict[str, float]:
    """p50 / p95 / max / mean in ms (NaN-free: empty lists give zeros)."""
    if not values:
        return {"n": 0, "p50": 0.0, "p95": 0.0, "max": 0.0, "mean": 0.0}
    a = np.asarray(values, np.float64) * scale
    return {
        "n": len(values),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


@dataclass
class EpisodeStats:
    """Counters of one episode. ``stall_s`` per block: time the robot waited from the moment the
    block was due (the tick after the previous block's last action) until it could play it;
    ``rtt_s`` per block: request sent -> reply decoded on the client (last attempt)."""

    steps: int = 0  # control ticks, played or held
    actions_played: int = 0
    hold_ticks: int = 0
    success: bool | None = None
    failure: str | None = None
    done: bool = False  # the robot reported the episode over
    aborted: str | None = None  # why the loop gave up, if it did
    chunks_started: int = 0
    blocks_received: int = 0
    blocks_played: int = 0
    replayed_blocks: int = 0
    rejected: Counter = field(default_factory=Counter)  # safety verdict reason -> count
    faults: Counter = field(default_factory=Counter)  # error code -> count
    reconnects: int = 0  # reconnections that reached a server that answered (not attempts)
    reconnect_attempts: int = 0
    interrupted: str | None = None  # set when the run stopped inside this episode (outage, signal)
    retries: int = 0
    stall_s: list[float] = field(default_factory=list)
    rtt_s: list[float] = field(default_factory=list)
    server_ms: list[float] = field(default_factory=list)
    wall_s: float = 0.0
    max_gap_s: float = 0.0  # longest time between two commands (played or held), client clock
    # where that longest gap ended, and what the loop's thread went through in it (realtime only,
    # Linux): involuntary context switches (preempted) and page faults (minor + major)
    max_gap_step: int = 0
    max_gap_preemptions: int = 0
    max_gap_page_faults: int = 0

    def summary(self) -> dict:
        """JSON-ready figures (latencies in ms)."""
        return {
            "success": self.success,
            "failure": self.failure,
            "done": self.done,
            "aborted": self.aborted,
            "steps": self.steps,
            "actions_played": self.actions_played,
            "hold_ticks": self.hold_ticks,
            "chunks_started": self.chunks_started,
            "blocks_received": self.blocks_received,
            "blocks_played": self.blocks_played,
            "replayed_blocks": self.replayed_blocks,
            "rejected": dict(self.rejected),
            "faults": dict(self.faults),
            "reconnects": self.reconnects,
            "reconnect_attempts": self.reconnect_attempts,
            "interrupted": self.interrupted,
            "retries": self.retries,
            "stall_ms": latency_summary(self.stall_s),
            "rtt_ms": latency_summary(self.rtt_s),
            "server_ms": latency_summary(self.server_ms, 1.0),
            "wall_s": self.wall_s,
            "max_command_gap_ms": self.max_gap_s * 1e3,
            "max_command_gap_step": self.max_gap_step,
            "max_command_gap_preemptions": self.max_gap_preemptions,
            "max_command_gap_page_faults": self.max_gap_page_faults,
        }
