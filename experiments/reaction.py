"""The expert next to the policy on the same recorded chunk: its own touch-swap sensitivity and the
reaction latency of both (used by :mod:`experiments.offline_metrics`).

**Expert replays.** At each chunk start the expert's plan state is cloned; a replay feeds the clone
the chunk's recorded observations for H steps with a chosen touch — block k's boundary frame
``touch[k]`` for all of block k, exactly what a streaming policy reads — and returns its commands.
Its privileged reads return what the recorded episode's state gave at that step, so a replay with
the recorded touch reproduces the recorded commands. Replays are open loop, as the policy's are:
the physics does not answer a changed command.

**Reaction latency.** A reaction onset is a boundary k ≥ 1 where the expert changed its plan and had
not at k − 1. The counterfactual holds the touch at the frame before the onset (``touch[k−1]`` for
blocks k …); the response of an actor is the distance (normalised action units, over the channels the
expert's reaction moves) between its commands with the recorded touch and with the counterfactual.
The reference is the expert's peak response within the onset's own block — the change touch should
cause in the next block; later the two plans drift further apart (a lift that went on vs one that
went back down), which says nothing about when the reaction came. Latency: control steps from the
onset's first step until the response reaches half the reference; an actor that never gets there
within the chunk did not react. Sizes: each actor's mean response over the onset's block; the gain
is the least-squares factor of the policy's change onto the expert's over that block (1: the
expert's reaction, 0: none, below 0: the wrong way) — a distance alone cannot tell the direction.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

HALF = 0.5  # of the expert's peak response in the onset's block: when an actor counts as having reacted


class RecordedPrivileged:
    """Stands in for the environment inside a replay: ``privileged()`` returns the recorded episode's
    privileged state at ``clock.t`` (the replaying expert's own step)."""

    def __init__(self, records: list[dict[str, Any]], clock: Any) -> None:
        self.records, self.clock = records, clock

    def privileged(self) -> dict[str, Any]:
        return self.records[min(self.clock.t, len(self.records) - 1)]


def clone_expert(expert: Any) -> Any:
    """The expert's plan state, copied (its environment shared, nothing recorded)."""
    twin = copy.copy(expert)
    for key, value in vars(expert).items():
        if key not in ("env", "corrections"):
            setattr(twin, key, copy.deepcopy(value))
    twin.corrections = None
    return twin


@dataclass
class ExpertTrace:
    """What an expert replay of one chunk needs, recorded with the episode."""

    state: Any  # the expert cloned at the chunk start
    proprio: np.ndarray  # (H, d_s) recorded, the episode's last one past its end
    privileged: list[dict[str, Any]]  # per step of the whole episode
    instruction: str


def expert_replay(trace: ExpertTrace, touch: np.ndarray, block: int) -> np.ndarray:
    """(K, B, d_a) the expert's commands over the chunk when block k reads ``touch[k]``."""
    expert = clone_expert(trace.state)
    expert.env = RecordedPrivileged(trace.privileged, expert)  # its clock: the expert's own step
    horizon = len(trace.proprio)
    actions = [
        expert.act(
            {"tactile": touch[i // block], "proprio": trace.proprio[i], "instruction": trace.instruction}
        )
        for i in range(horizon)
    ]
    return np.stack(actions).reshape(horizon // block, block, -1)


def onsets(reacted: np.ndarray) -> list[int]:
    """Boundaries k ≥ 1 where the expert reacted and had not at k − 1."""
    return [k for k in range(1, len(reacted)) if reacted[k] and not reacted[k - 1]]


def held_touch(touch: np.ndarray, k: int) -> np.ndarray:
    """The counterfactual of onset k: blocks k … read the frame before it."""
    held = touch.copy()
    held[k:] = touch[k - 1]
    return held


def response(own: np.ndarray, held: np.ndarray, scale: np.ndarray, k: int, dims: np.ndarray) -> np.ndarray:
    """Per control step from onset k's first step: the normalised distance over ``dims``."""
    diff = ((own - held) / scale).reshape(-1, own.shape[-1])[k * own.shape[1] :, dims]
    return np.linalg.norm(diff, axis=1)


def latency(resp: np.ndarray, threshold: float) -> int | None:
    """Steps until ``resp`` first reaches ``threshold``; None if it never does."""
    hit = np.flatnonzero(resp >= threshold)
    return int(hit[0]) if len(hit) else None


def reaction_record(
    expert_own: np.ndarray,
    expert_held: np.ndarray,
    policy_own: np.ndarray,
    policy_held: np.ndarray,
    k: int,
    scale: np.ndarray,
) -> dict[str, Any] | None:
    """Latency and size of both actors' responses to onset k; None when the expert's commands do not
    move within the onset's block (its reaction shows later, if at all)."""
    block = expert_own.shape[1]
    moved = np.abs(expert_own[k] - expert_held[k]).max(axis=0)
    dims = np.flatnonzero(moved > 1e-9)
    if not len(dims):
        return None
    exp = response(expert_own, expert_held, scale, k, dims)
    pol = response(policy_own, policy_held, scale, k, dims)
    threshold = HALF * float(exp[:block].max())
    d_exp = ((expert_own[k] - expert_held[k]) / scale)[:, dims]
    d_pol = ((policy_own[k] - policy_held[k]) / scale)[:, dims]
    return {
        "expert_latency": latency(exp, threshold),
        "policy_latency": latency(pol, threshold),
        "expert_size": float(exp[:block].mean()),
        "policy_size": float(pol[:block].mean()),
        "policy_gain": float((d_pol * d_exp).sum() / (d_exp**2).sum()),
    }


def reaction_summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per task: how many onsets, the median latencies (steps), how often and how much the policy moved."""
    if not records:
        return {"onsets": 0}
    policy = [r["policy_latency"] for r in records if r["policy_latency"] is not None]
    return {
        "onsets": len(records),
        "expert_latency_steps_median": float(np.median([r["expert_latency"] for r in records])),
        "policy_latency_steps_median": float(np.median(policy)) if policy else None,
        "policy_reacted_fraction": len(policy) / len(records),
        "size_ratio_policy_to_expert": float(np.mean([r["policy_size"] / r["expert_size"] for r in records])),
        "policy_gain_mean": float(np.mean([r["policy_gain"] for r in records])),
    }
