"""Block-aligned scripted experts.

An expert follows a time-indexed nominal plan and may change it only at block boundaries (every B = 5
control steps), from the observation the policy also gets there: an expert that reacts every step is
not learnable by a block-streaming policy (DESIGN.md §6). The non-reactive variant may change its plan
only at chunk starts (every H = 50 steps): the nominal plan fixed at chunk start.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tacforcing.sim.spec import BLOCK, HORIZON

HOME = {"lh": np.array([-0.15, 0.0, 0.25]), "rh": np.array([0.15, 0.0, 0.25])}
HAND_SLICE = {"lh": slice(0, 8), "rh": slice(8, 16)}
TIP_BELOW_PALM = 0.07  # m from the palm centre down to the fingertip pads' centre
CONTACT_CLOSURE = 0.052  # closure (m) at which a pad touches the plane y = 0 of the hand
FINGER_KP = 500.0  # N/m: the finger servo gain (see lh_hand.xml)
SLIP_THRESHOLD = 0.005  # m/s: detected every slip onset with no false positive (DESIGN.md §8)
TACTILE_INDEX = {"lh": (0, 1), "rh": (2, 3)}


class Expert:
    """Subclasses implement `setup()` (read the privileged state), `react(obs)` and `plan(t)`."""

    def __init__(self, env: Any, reactive: bool = True) -> None:
        self.env, self.reactive = env, reactive
        self.period = BLOCK if reactive else HORIZON
        self.t = 0

    def reset(self) -> None:
        self.t = 0
        self.setup()

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        if self.t % self.period == 0:
            self.react(obs)
        action = self.plan(self.t)
        self.t += 1
        return np.asarray(action, dtype=np.float32)

    def setup(self) -> None:
        raise NotImplementedError

    def react(self, obs: dict[str, Any]) -> None:
        raise NotImplementedError

    def plan(self, t: int) -> np.ndarray:
        raise NotImplementedError


def hand_action(
    hand: str, wrist_world: np.ndarray, closure: float, rpy: tuple[float, ...] = (0, 0, 0)
) -> np.ndarray:
    """One hand's 8 action values for a palm-centre position in world coordinates."""
    return np.concatenate([wrist_world - HOME[hand], rpy, [closure, closure]])


def max_slip(obs: dict[str, Any], hand: str) -> float:
    return float(max(obs["tactile"][i, 1].max() for i in TACTILE_INDEX[hand]))


def ramp(t: float, t0: float, t1: float) -> float:
    """0 before t0, 1 after t1, linear in between."""
    return float(np.clip((t - t0) / max(t1 - t0, 1e-9), 0.0, 1.0))
