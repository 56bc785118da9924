"""Lift an empty can, hold it, and keep holding it while it is filled at a moment nobody announces.

The can starts empty (0.5 kg). At a hidden step drawn from FILL_ONSET 1.5-2.0 kg flow in over
FILL_STEPS control steps (sand poured from above: a downward load on the can, invisible to the
cameras); the pads' friction is hidden too. The can dents when the mean grip of the last CRUSH_WINDOW
steps exceeds CRUSH_RATIO x its current weight per finger, so the grip that holds the full can crushes
the empty one: no constant grip, and no grip schedule blind to the onset, holds both. Touch says when:
the pads' shear along the fingers grows with the weight as it flows in, and slip starts at once when
the grip falls behind. The episode lasts four chunks, and the onset falls in the second or third.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import FillSchedule, Outcome, Task, WindowedForce, pinch_force

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

REST_Z = 0.05
LIFT_GOAL = 0.08  # m above rest
HOLD_STEPS = 15  # after the fill has ended
EMPTY_MASS = 0.5  # kg
FILL_MASS = (1.5, 2.0)  # kg, uniform
FILL_ONSET = (50, 139)  # control step the fill starts, uniform integer (inclusive)
FILL_STEPS = 30
FRICTION_RANGE = (0.6, 1.0)
CRUSH_RATIO = 2.0  # per-finger crush force / the can's current weight
CRUSH_WINDOW = 3  # control steps: a can deforms over tens of milliseconds, not in one physics step
GRAVITY = 9.81


@register_task
@dataclass
class LiftCan(Task):
    name: str = "lift_can"
    instruction: str = "pick up the can and hold it steady while it fills"
    max_steps: int = 200
    decisive: ClassVar[str] = "fill_mass"  # the hidden variable success is studied against

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        friction = float(rng.uniform(*FRICTION_RANGE))
        self.fill = FillSchedule.draw(rng, FILL_MASS, FILL_ONSET, FILL_STEPS)
        xy = np.array([0.15, 0.0]) + rng.uniform(-0.01, 0.01, size=2)
        physics.set_mass("can", EMPTY_MASS)
        physics.set_friction("can", friction)
        physics.reset()
        adr = physics.model.joint("can").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [xy[0], xy[1], REST_Z]
        physics.forward()
        self.hidden = {"friction": friction, **self.fill.hidden()}
        self._grip = WindowedForce(CRUSH_WINDOW)
        self._peak, self._held = 0.0, 0

    def weight(self, step: int) -> float:
        """The can's weight (N) during control step `step`."""
        return (EMPTY_MASS + self.fill.added_mass(step)) * GRAVITY

    def before_step(self, physics: Physics, step: int) -> None:
        physics.set_external_force("can", [0.0, 0.0, -self.fill.added_mass(step) * GRAVITY])

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        lift = physics.body_pos("can")[2] - REST_Z
        if self._grip.add(pinch_force(physics, "rh", physics.geom_ids("can"))) > CRUSH_RATIO * self.weight(
            step
        ):
            return Outcome(failure="crushed")
        self._peak = max(self._peak, lift)
        if self._peak > 0.03 and lift < 0.01:
            return Outcome(failure="dropped")
        self._held = self._held + 1 if lift > LIFT_GOAL and step >= self.fill.end else 0
        if self._held >= HOLD_STEPS:
            return Outcome(success=True)
        if step + 1 >= self.max_steps:
            return Outcome(failure="slipped")
        return Outcome()

    def revealed(self, step: int) -> bool:
        return step >= self.fill.onset

    def probe_targets(self, step: int) -> dict[str, float]:
        """What decides the grip at `step`: the mass landed so far (and, on the bar, its moment)."""
        return {"added_mass": self.fill.added_mass(step)}

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        return {"can_pos": physics.body_pos("can"), **self.hidden}
