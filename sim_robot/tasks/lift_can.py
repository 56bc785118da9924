"""Lift a can whose weight (fill) and surface friction are hidden, without letting it slip or crushing it.

The can's wall strength scales with its fill: a nearly empty can dents under a grip a full one needs
(crush limit per finger = CRUSH_RATIO x its weight). The grip that holds it without slipping is
weight / (2 x friction) per finger; the two ends of the band differ by 2.4-4x, while the required
grip itself spans about 40x across episodes: no constant grip fits most cans. Touch says which:
slip appears along the pads as soon as the lift starts with too light a grip, shear shows the weight.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import Outcome, Task, pinch_force

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

REST_Z = 0.05
LIFT_GOAL = 0.08  # m above rest
HOLD_STEPS = 10
MASS_RANGE = (0.06, 1.5)  # kg, log-uniform
FRICTION_RANGE = (0.6, 1.0)
CRUSH_RATIO = 2.0  # per-finger crush force / can weight
GRAVITY = 9.81


def crush_limit(mass: float) -> float:
    """Per-finger force (N) that dents the can."""
    return CRUSH_RATIO * mass * GRAVITY


def required_grip(mass: float, friction: float) -> float:
    """Per-finger normal force (N) at which the can just stops slipping (two pads share the weight)."""
    return mass * GRAVITY / (2.0 * friction)


@register_task("lift_can")
@dataclass
class LiftCan(Task):
    name: str = "lift_can"
    scene: str = "lift_can"
    instruction: str = "pick up the can with the right hand and lift it without dropping or crushing it"
    max_steps: int = 120

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        mass = float(np.exp(rng.uniform(*np.log(MASS_RANGE))))
        friction = float(rng.uniform(*FRICTION_RANGE))
        xy = np.array([0.15, 0.0]) + rng.uniform(-0.01, 0.01, size=2)
        physics.set_mass("can", mass)
        physics.set_friction("can", friction)
        physics.reset()
        adr = physics.model.joint("can").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [xy[0], xy[1], REST_Z]
        physics.forward()
        self.hidden = {
            "mass": mass,
            "friction": friction,
            "crush_limit": crush_limit(mass),
            "required_grip": required_grip(mass, friction),
        }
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
