"""Block-aligned scripted experts.

An expert follows a time-indexed nominal plan and may change it only at block boundaries (every B = 5
control steps), from the observation the policy also gets there: an expert that reacts every step is
not learnable by a block-streaming policy (DESIGN.md §6). `reactive=False` is a touch-free plan: it
never reacts, and `plan_params` choose which constant plan (`touch_free_grid()` lists the candidates a
user trying hard would search; `expert_eval` picks the best on its own seeds).
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import numpy as np

from tacforcing.sim.spec import BLOCK

HOME = {"lh": np.array([-0.15, 0.0, 0.25]), "rh": np.array([0.15, 0.0, 0.25])}
HAND_SLICE = {"lh": slice(0, 8), "rh": slice(8, 16)}
TIP_BELOW_PALM = 0.07  # m from the palm centre down to the fingertip pads' centre
CONTACT_CLOSURE = 0.052  # closure (m) at which a pad touches the plane y = 0 of the hand
FINGER_KP = 500.0  # N/m: the finger servo gain (see lh_hand.xml)
SLIP_THRESHOLD = 0.005  # m/s: detected every slip onset with no false positive (DESIGN.md §8)


class Expert:
    """Subclasses implement `setup()` (read the privileged state), `react(obs)` and `plan(t)`, and
    declare their touch-free plan parameters in `default_plan` / `touch_free_grid`."""

    default_plan: ClassVar[dict[str, float]] = {}

    def __init__(
        self,
        env: Any,
        reactive: bool = True,
        plan: dict[str, float] | None = None,
        touch_period: int | None = BLOCK,
    ) -> None:
        unknown = set(plan or {}) - set(self.default_plan)
        if unknown:
            raise ValueError(f"unknown plan parameters {sorted(unknown)}; known: {sorted(self.default_plan)}")
        if touch_period is not None and touch_period < 1:
            raise ValueError(
                f"touch_period must be a positive number of control steps or None, got {touch_period}"
            )
        self.env, self.reactive = env, reactive
        # The information-latency oracle: the expert reads touch (and reacts to it) only every
        # `touch_period` control steps; None = never. The default, BLOCK, is what demonstrations use.
        self.touch_period = touch_period
        self.params = {**self.default_plan, **(plan or {})}
        self.t = 0
        self.reaction_steps: list[int] = []  # steps at which a reaction changed the plan
        # Set to a list to record (step, touch, proprio, change of the next block's mean action) at
        # each reaction.
        self.corrections: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] | None = None

    @classmethod
    def touch_free_grid(cls) -> list[dict[str, float]]:
        """Candidate constant plans for the touch-free baseline (override per task)."""
        return [dict(cls.default_plan)]

    def reset(self) -> None:
        self.t = 0
        self.reaction_steps = []
        self.setup()

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        if self.reactive and self.touch_period is not None and self.t % self.touch_period == 0:
            before = self._twin()
            if self.corrections is None:
                self.react(obs)
            else:
                self._react_recorded(obs)
            if self._plan_changed(before):
                self.reaction_steps.append(self.t)
        action = self.plan(self.t)
        self.t += 1
        return np.asarray(action, dtype=np.float32)

    def _react_recorded(self, obs: dict[str, Any]) -> None:
        """React, and record (touch, the block's change of plan) against the plan without reacting."""
        before = self._twin()
        self.react(obs)
        after = self._twin()
        unchanged = np.array([before.plan(self.t + i) for i in range(BLOCK)])
        changed = np.array([after.plan(self.t + i) for i in range(BLOCK)])
        delta = (changed - unchanged).mean(axis=0)
        self.corrections.append((self.t, obs["tactile"].copy(), obs["proprio"].copy(), delta))

    def _plan_changed(self, before: Expert) -> bool:
        """Whether the reaction just made changed the next block's commands (memory alone is no reaction)."""
        after = self._twin()
        return any(not np.allclose(before.plan(self.t + i), after.plan(self.t + i)) for i in range(BLOCK))

    def _twin(self) -> Expert:
        twin = copy.copy(self)
        for key, value in vars(self).items():
            if key not in ("env", "corrections", "reaction_steps"):
                setattr(twin, key, copy.deepcopy(value))
        return twin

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


def ramp(t: float, t0: float, t1: float) -> float:
    """0 before t0, 1 after t1, linear in between."""
    return float(np.clip((t - t0) / max(t1 - t0, 1e-9), 0.0, 1.0))
