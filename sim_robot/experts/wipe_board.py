"""Polishing: scrub the stroke pressing the index pad; every block, trim the press to the drag felt.

The trim uses touch alone: the index pad's drag and normal force in the frame at the block boundary
(the same frame a policy gets) give the friction under the pad, and the press moves towards the one
that puts the drag at the band's middle at that friction. Inside a dead band around the middle it
holds its press, so it first reacts when the polish sets; from then on it follows closely. Touch-free plans press at one closure, or
switch at a chosen step to a second one (a blind guess of when the polish sets).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tacforcing.sim.experts.base import Expert, ramp
from tacforcing.sim.registry import register_expert
from tacforcing.sim.tasks.wipe_board import (
    CONTACT_CLOSURE,
    INDEX_PAD,
    NOMINAL_PRESS,
    pad_drag,
    scrub_action,
)
from tacforcing.sim.touch import pad_summary

DRAG_TARGET = 0.7  # N: below the band's middle, where the setting polish pushes the drag
DEADBAND = 0.25  # N of drag around the target before the first trim: the easel's sway stays inside
TRACK_DEADBAND = 0.1  # N once trimming: the set polish is followed closely
PRESS_STIFFNESS = 410.0  # N/m: normal force per closure past contact (measured: finger servo, pad, wrist)
TRIM_GAIN = 0.8  # of the press error, per block
MIN_SLIDE = 0.03  # m/s: at the stroke's turns the pad stops and its drag says nothing of friction
MIN_PRESS = 0.001  # m past contact: never let the pad leave the board


@register_expert("wipe_board")
class WipeBoardExpert(Expert):
    default_plan: ClassVar[dict[str, float]] = {
        "press": NOMINAL_PRESS,
        "late_press": NOMINAL_PRESS,
        "late_step": 0.0,
        "ramp": 30.0,
    }

    @classmethod
    def touch_free_grid(cls) -> list[dict[str, float]]:
        base = dict(cls.default_plan)
        constant = [{**base, "press": p, "late_press": p} for p in np.linspace(0.004, 0.024, 21).round(4)]
        schedules = [
            {**base, "late_press": p, "late_step": float(s), "ramp": r}
            for p in (0.0035, 0.0045, 0.0055)
            for s in range(50, 151, 10)
            for r in (30.0, 60.0)
        ]
        return constant + schedules

    def setup(self) -> None:
        self.press, self.tracking = NOMINAL_PRESS, False
        self.centre = float(self.env.privileged()["stroke_centre"])  # where the hand is: in view

    def react(self, obs: dict[str, Any]) -> None:
        s = pad_summary(obs["tactile"])[INDEX_PAD]
        drag, normal = pad_drag(obs["tactile"]), s[0]
        if abs(s[3]) < MIN_SLIDE or normal < 0.2:
            return
        friction = drag / normal  # the sensor's aliasing and a jittering press scale both alike
        wanted = DRAG_TARGET / (friction * PRESS_STIFFNESS)  # the press that gives the target drag
        band = TRACK_DEADBAND if self.tracking else DEADBAND
        if abs(wanted - self.press) * PRESS_STIFFNESS * friction > band:  # the drag it is off by
            self.press = max(self.press + TRIM_GAIN * (wanted - self.press), MIN_PRESS)
            self.tracking = True

    def plan(self, t: int) -> np.ndarray:
        if self.reactive:
            press = self.press
        else:
            p = self.params
            mix = ramp(t, p["late_step"], p["late_step"] + p["ramp"]) if p["late_step"] > 0 else 0.0
            press = p["press"] + (p["late_press"] - p["press"]) * mix
        return scrub_action(t, CONTACT_CLOSURE + press, self.centre)
