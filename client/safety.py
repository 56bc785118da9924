"""Checks every block before any of its actions reaches the robot.

A block is rejected whole (never clipped or repaired) when it is not (B, d_a), holds a NaN or
infinity, leaves the robot's declared limits, or changes any dimension by more than ``max_step``
between consecutive ticks (its first action is compared with the robot's current target). The loop
then holds the robot and starts a fresh chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tacforcing.client.robots.base import RobotSpec


@dataclass(frozen=True)
class Verdict:
    ok: bool
    reason: str = ""  # "" | "shape" | "non_finite" | "out_of_limits" | "step_too_large"
    detail: str = ""


OK = Verdict(True)


@dataclass(frozen=True)
class SafetyLimits:
    low: np.ndarray
    high: np.ndarray
    max_step: np.ndarray
    tolerance: float = 1e-6  # float32 round-off at the limits is not a violation

    @classmethod
    def from_spec(cls, spec: RobotSpec) -> SafetyLimits:
        return cls(
            np.asarray(spec.action_low, np.float32),
            np.asarray(spec.action_high, np.float32),
            np.asarray(spec.max_step, np.float32),
        )


def check_block(actions: np.ndarray, previous: np.ndarray, limits: SafetyLimits, block_size: int) -> Verdict:
    """Whether ``actions`` (B, d_a) may be played after the robot's current target ``previous`` (d_a,)."""
    actions = np.asarray(actions)
    d_a = limits.low.shape[0]
    if actions.shape != (block_size, d_a) or actions.dtype.kind != "f":
        return Verdict(
            False, "shape", f"got {actions.dtype} {list(actions.shape)}, expected ({block_size}, {d_a})"
        )
    if not np.isfinite(actions).all():
        return Verdict(False, "non_finite", f"{int((~np.isfinite(actions)).sum())} NaN/inf values")
    tol = limits.tolerance
    outside = (actions < limits.low - tol) | (actions > limits.high + tol)
    if outside.any():
        step, dim = map(int, np.argwhere(outside)[0])
        return Verdict(
            False,
            "out_of_limits",
            f"action {step} dim {dim} = {actions[step, dim]:.4g} outside "
            f"[{limits.low[dim]:.4g}, {limits.high[dim]:.4g}]",
        )
    path = np.concatenate([np.asarray(previous, np.float32)[None], actions])
    jumps = np.abs(np.diff(path, axis=0)) > limits.max_step + tol
    if jumps.any():
        step, dim = map(int, np.argwhere(jumps)[0])
        return Verdict(
            False,
            "step_too_large",
            f"action {step} dim {dim} moves {abs(path[step + 1, dim] - path[step, dim]):.4g} "
            f"> max_step {limits.max_step[dim]:.4g}",
        )
    return OK
