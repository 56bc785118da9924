"""Lift a long bar with both hands, level, while its weight, friction and centre of mass are hidden.

The centre of mass sits anywhere within ±7 cm of the middle, so one hand carries 21-79 % of the
weight: each hand needs its own grip, and only that hand's touch (slip, and the shear of its share of
the weight) says so. Like the can, the bar dents under a grip far beyond what its weight needs. A hand
that slips lets its end sag: the bar tilts. This is the bimanual task.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import Outcome, Task, pinch_force

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

REST_Z = 0.02
LIFT_GOAL = 0.08
HOLD_STEPS = 10
MAX_TILT = 0.15  # rad about the grasp axis
GRASP_X = 0.12  # m: each hand's grasp point from the bar's middle
MASS_RANGE = (0.12, 2.0)  # kg, log-uniform
FRICTION_RANGE = (0.6, 1.0)
COM_RANGE = 0.07  # m, uniform ±
CRUSH_RATIO = 1.2  # per-finger crush force / bar weight
GRAVITY = 9.81


def crush_limit(mass: float) -> float:
    """Per-finger crush force (N), the same at both ends."""
    return CRUSH_RATIO * mass * GRAVITY


def load_share(com: float, hand: str) -> float:
    """Fraction of the weight the hand carries (lever rule about the two grasp points)."""
    right = 0.5 + com / (2 * GRASP_X)
    return right if hand == "rh" else 1.0 - right


@register_task("lift_bar")
@dataclass
class LiftBar(Task):
    name: str = "lift_bar"
    scene: str = "lift_bar"
    instruction: str = "grasp the bar with both hands and lift it level"
    max_steps: int = 120

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        mass = float(np.exp(rng.uniform(*np.log(MASS_RANGE))))
        friction, com = float(rng.uniform(*FRICTION_RANGE)), float(rng.uniform(-COM_RANGE, COM_RANGE))
        physics.set_mass("bar", mass)
        physics.set_com("bar", [com, 0.0, 0.0])
        physics.set_friction("bar", friction)
        physics.reset()
        adr = physics.model.joint("bar").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), REST_Z]
        physics.forward()
        self.hidden = {
            "mass": mass,
            "friction": friction,
            "com_offset": com,
            "crush_limit": crush_limit(mass),
            **{
                f"required_grip_{h}": load_share(com, h) * mass * GRAVITY / (2 * friction)
                for h in ("lh", "rh")
            },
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
