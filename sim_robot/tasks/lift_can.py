"""Lift a can whose mass and friction are hidden, without letting it slip and without crushing it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tacforcing.sim.physics import Physics
from tacforcing.sim.tasks.base import Outcome, Task, pinch_force, set_mass

REST_Z = 0.05
LIFT_GOAL = 0.08  # m above rest
HOLD_STEPS = 10


def crush_limit(mass: float) -> float:
    """Per-finger force (N) that crushes the can. It rises with mass (a heavier can is sturdier); with a
    constant limit one strong grip would win every episode and touch would not matter (DESIGN.md §8)."""
    return 4.0 + 18.0 * mass


@dataclass
class LiftCan(Task):
    name: str = "lift_can"
    scene: str = "lift_can"
    instruction: str = "pick up the can with the right hand and lift it without dropping or crushing it"
    max_steps: int = 120

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        mass, friction = rng.uniform(0.1, 0.8), rng.uniform(0.3, 1.2)
        xy = np.array([0.15, 0.0]) + rng.uniform(-0.01, 0.01, size=2)
        set_mass(physics, "can", mass)
        physics.model.geom_friction[physics.model.geom("can").id, 0] = friction
        physics.reset()
        adr = physics.model.joint("can").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [xy[0], xy[1], REST_Z]
        physics.forward()
        self.hidden = {"mass": mass, "friction": friction, "crush_limit": crush_limit(mass)}
        self._peak, self._held = 0.0, 0

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        lift = physics.body_pos("can")[2] - REST_Z
        if pinch_force(physics, "rh", physics.geom_ids("can")) > self.hidden["crush_limit"]:
            return Outcome(failure="crushed")
        self._peak = max(self._peak, lift)
        if self._peak > 0.03 and lift < 0.01:
            return Outcome(failure="dropped")
        self._held = self._held + 1 if lift > LIFT_GOAL else 0
        if self._held >= HOLD_STEPS:
            return Outcome(success=True)
        if step + 1 >= self.max_steps:
            return Outcome(failure="slipped" if self._peak < LIFT_GOAL else "dropped")
        return Outcome()

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        return {"can_pos": physics.body_pos("can"), **self.hidden}
