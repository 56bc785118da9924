"""Lift a long bar with both hands, level, while its mass, friction and centre of mass are hidden.

The hidden centre of mass loads one hand more than the other: only that hand's touch says it must
tighten. This is the bimanual task."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tacforcing.sim.physics import Physics
from tacforcing.sim.tasks.base import Outcome, Task, pinch_force, set_mass

REST_Z = 0.02
LIFT_GOAL = 0.08
HOLD_STEPS = 10
MAX_TILT = 0.3  # rad about the grasp axis


def crush_limit(mass: float) -> float:
    """Per-finger crush force (N); rises with mass for the same reason as the can's (DESIGN.md §8)."""
    return 4.0 + 16.0 * mass


@dataclass
class LiftBar(Task):
    name: str = "lift_bar"
    scene: str = "lift_bar"
    instruction: str = "grasp the bar with both hands and lift it level"
    max_steps: int = 120

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        mass, friction, com = rng.uniform(0.2, 1.0), rng.uniform(0.3, 1.0), rng.uniform(-0.08, 0.08)
        bid = physics.model.body("bar").id
        set_mass(physics, "bar", mass)
        physics.model.body_ipos[bid] = [com, 0.0, 0.0]
        physics.model.geom_friction[physics.model.geom("bar").id, 0] = friction
        physics.reset()
        adr = physics.model.joint("bar").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), REST_Z]
        physics.forward()
        self.hidden = {
            "mass": mass,
            "friction": friction,
            "com_offset": com,
            "crush_limit": crush_limit(mass),
        }
        self._peak, self._held = 0.0, 0

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        geoms = physics.geom_ids("bar")
        if max(pinch_force(physics, h, geoms) for h in ("lh", "rh")) > self.hidden["crush_limit"]:
            return Outcome(failure="crushed")
        x_axis = physics.body_mat("bar")[:, 0]
        tilt = abs(np.arcsin(np.clip(x_axis[2], -1, 1)))
        lift = physics.body_pos("bar")[2] - REST_Z
        if tilt > MAX_TILT:
            return Outcome(failure="tilted")
        self._peak = max(self._peak, lift)
        if self._peak > 0.03 and lift < 0.01:
            return Outcome(failure="dropped")
        self._held = self._held + 1 if lift > LIFT_GOAL else 0
        if self._held >= HOLD_STEPS:
            return Outcome(success=True)
        if step + 1 >= self.max_steps:
            return Outcome(failure="slipped")
        return Outcome()

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        return {"bar_pos": physics.body_pos("bar"), **self.hidden}
