"""Lift a long bar with both hands, level, and keep it so while a load lands on it at a hidden moment.

The bar starts light (0.4 kg, centred). At a hidden step drawn from LOAD_ONSET, 1.4-2.2 kg flow onto it
over LOAD_STEPS control steps at a hidden point within ±7 cm of its middle (invisible to the cameras),
so one hand ends up carrying up to three quarters of the weight; the pads' friction is hidden too.
Each hand needs its own grip, and only that hand's touch (its pads' shear, and slip) says how much and
when. The bar dents under a per-finger grip beyond CRUSH_RATIO x its current weight (mean of the last
CRUSH_WINDOW steps): the grip the loaded end needs crushes the empty bar. A hand that slips lets its
end sag: the bar tilts. This is the bimanual task; it lasts four chunks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import FillSchedule, Outcome, Task, WindowedForce, pinch_force

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

REST_Z = 0.02
LIFT_GOAL = 0.08
HOLD_STEPS = 15  # after the load has landed
MAX_TILT = 0.15  # rad about the grasp axis
GRASP_X = 0.12  # m: each hand's grasp point from the bar's middle
BAR_MASS = 0.4  # kg, the bar alone
LOAD_MASS = (1.4, 2.2)  # kg, uniform
LOAD_ONSET = (50, 139)  # control step the load starts to land, uniform integer (inclusive)
LOAD_STEPS = 30
LOAD_RANGE = 0.07  # m: where along the bar the load lands, uniform ±
FRICTION_RANGE = (0.6, 1.0)
CRUSH_RATIO = 2.0  # per-finger crush force / the bar's current weight
CRUSH_WINDOW = 3
GRAVITY = 9.81


def load_share(com: float, hand: str) -> float:
    """Fraction of the weight the hand carries (lever rule about the two grasp points)."""
    right = 0.5 + com / (2 * GRASP_X)
    return right if hand == "rh" else 1.0 - right


def combined_com(load_mass: float, load_x: float) -> float:
    """Centre of mass of the bar with its load landed (m from the middle, along the bar)."""
    return load_mass * load_x / (BAR_MASS + load_mass)


@register_task
@dataclass
class LiftBar(Task):
    name: str = "lift_bar"
    instruction: str = "lift the bar level with both hands and hold it as it is loaded"
    max_steps: int = 200
    decisive: ClassVar[str] = "load_x"  # the hidden variable success is studied against

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        friction = float(rng.uniform(*FRICTION_RANGE))
        self.load = FillSchedule.draw(rng, LOAD_MASS, LOAD_ONSET, LOAD_STEPS)
        self.load_x = float(rng.uniform(-LOAD_RANGE, LOAD_RANGE))
        physics.set_mass("bar", BAR_MASS)
        physics.set_friction("bar", friction)
        physics.reset()
        adr = physics.model.joint("bar").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), REST_Z]
        physics.forward()
        self.hidden = {"friction": friction, **self.load.hidden(), "load_x": self.load_x}
        self._grip = WindowedForce(CRUSH_WINDOW)
        self._peak, self._held = 0.0, 0

    def weight(self, step: int) -> float:
        return (BAR_MASS + self.load.added_mass(step)) * GRAVITY

    def before_step(self, physics: Physics, step: int) -> None:
        point = physics.body_pos("bar") + physics.body_mat("bar")[:, 0] * self.load_x
        force = [0.0, 0.0, -self.load.added_mass(step) * GRAVITY]
        physics.set_external_force("bar", force, point=point)

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        geoms = physics.geom_ids("bar")
        grip = self._grip.add(max(pinch_force(physics, h, geoms) for h in ("lh", "rh")))
        if grip > CRUSH_RATIO * self.weight(step):
            return Outcome(failure="crushed")
        x_axis = physics.body_mat("bar")[:, 0]
        tilt = abs(np.arcsin(np.clip(x_axis[2], -1, 1)))
        lift = physics.body_pos("bar")[2] - REST_Z
        if tilt > MAX_TILT:
            return Outcome(failure="tilted")
        self._peak = max(self._peak, lift)
        if self._peak > 0.03 and lift < 0.01:
            return Outcome(failure="dropped")
        self._held = self._held + 1 if lift > LIFT_GOAL and step >= self.load.end else 0
        if self._held >= HOLD_STEPS:
            return Outcome(success=True)
        if step + 1 >= self.max_steps:
            return Outcome(failure="slipped")
        return Outcome()

    def revealed(self, step: int) -> bool:
        return step >= self.load.onset

    def probe_targets(self, step: int) -> dict[str, float]:
        """What decides the grip at `step`: the mass landed so far (and, on the bar, its moment)."""
        added = self.load.added_mass(step)
        return {"added_mass": added, "load_moment": added * self.load_x}

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        return {"bar_pos": physics.body_pos("bar"), **self.hidden}
