"""Reaction latency in closed loop, on a policy's own rollout with the expert labelling beside it.

The labelling expert records, at each of its block boundaries, how reacting to the touch it read
changed the mean of its next block (``Expert.corrections``). An onset is a boundary t0 where that
change is non-zero and was zero at the boundary before: a touch event as the *policy's* episode met
it. Over the two blocks from t0 (what the tasks demand: the reaction within two blocks), each
actor's command change since step t0 − 1 is projected onto the expert's correction: 1 is the
expert's whole reaction, 0 none. Latency: steps from t0 until that fraction reaches one half and
stays there to the window's end (a command that only wanders across the line is no reaction), for
the expert's labels and for the policy's executed commands alike (both also carry their own plan's
progress along the same direction); None: not within the two blocks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

HALF = 0.5
WINDOW_BLOCKS = 2


def onset_corrections(
    corrections: list[tuple[int, Any, Any, np.ndarray]], block: int
) -> list[tuple[int, np.ndarray]]:
    """(t0, correction) of every onset after the first block."""
    changed = {t: delta for t, _, _, delta in corrections if np.abs(delta).max() > 1e-9}
    return [(t, d) for t, d in sorted(changed.items()) if t >= block and t - block not in changed]


def fraction_reached(commands: np.ndarray, t0: int, delta: np.ndarray, window: int) -> np.ndarray:
    """Per step from t0: the command change since t0 − 1 projected onto ``delta``, as a fraction of it."""
    moved = commands[t0 : t0 + window] - commands[t0 - 1]
    return moved @ delta / float(delta @ delta)


def first_at_half(fraction: np.ndarray) -> int | None:
    """The first step from which ``fraction`` stays at or above HALF to the end; None if none does."""
    below = np.flatnonzero(fraction < HALF)
    first = 0 if not len(below) else int(below[-1]) + 1
    return first if first < len(fraction) else None


def closed_loop_reactions(
    labels: np.ndarray,
    executed: np.ndarray,
    corrections: list[tuple[int, Any, Any, np.ndarray]],
    block: int,
) -> list[dict[str, Any]]:
    """One record per onset: its step and both actors' latencies (steps, None: not within the window)."""
    window = WINDOW_BLOCKS * block
    records = []
    for t0, delta in onset_corrections(corrections, block):
        if t0 >= len(labels):
            continue
        records.append(
            {
                "step": int(t0),
                "expert_latency": first_at_half(fraction_reached(labels, t0, delta, window)),
                "policy_latency": first_at_half(fraction_reached(executed, t0, delta, window)),
            }
        )
    return records


def reaction_summary(records: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Onsets over a set of rollouts, how often each actor got halfway within the window, median steps."""
    if not records:
        return None
    out: dict[str, Any] = {"onsets": len(records)}
    for actor in ("expert", "policy"):
        hits = [r[f"{actor}_latency"] for r in records if r[f"{actor}_latency"] is not None]
        out[f"{actor}_reacted_fraction"] = len(hits) / len(records)
        out[f"{actor}_latency_steps_median"] = float(np.median(hits)) if hits else None
    return out
