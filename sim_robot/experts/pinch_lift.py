"""Grasp-and-lift experts (lift_can, lift_bar): a pinch that holds the empty object, then follows its load.

The plan (where to grasp) uses privileged object poses; the reaction uses only touch: at each touch
reading, a hand grips at least SHEAR_GAIN x the shear its pads carry along the fingers plus
GRIP_MARGIN (never loosening), and a hand whose pads report slip along the fingers faster than SLIP_THRESHOLD tightens
by GRIP_GAIN and goes back down for a block while the grip catches up. Touch-free plans grip at
`grip` and, at a chosen step, ramp to `late_grip` over `ramp` steps: a schedule blind to the load."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tacforcing.sim.experts.base import (
    CONTACT_CLOSURE,
    FINGER_KP,
    HAND_SLICE,
    HOME,
    SLIP_THRESHOLD,
    TIP_BELOW_PALM,
    Expert,
    hand_action,
    ramp,
)
from tacforcing.sim.registry import register_expert
from tacforcing.sim.spec import BLOCK
from tacforcing.sim.tasks.lift_bar import GRASP_X
from tacforcing.sim.touch import carried_shear, load_slip

T_APPROACH, T_CLOSE = 12, 18  # steps: reach the grasp pose, then finish closing
LIFT_RATE = 0.004  # m per control step
LIFT_TOP = 0.11
GRIP_START = 6.5  # N per finger: holds the empty can at the lowest friction, crushes none
GRIP_GAIN = 1.5  # grip multiplier per reading with slip
GRIP_MAX = 24.0  # N: the finger servos' force limit
# grip >= SHEAR_GAIN x (the shear a pad carries + its growth since the last reading) + GRIP_MARGIN:
# the gain covers the lowest friction (1 / 0.6), the lead covers a load still growing.
SHEAR_GAIN, GRIP_MARGIN = 1.8, 1.5
NEVER = 1e6  # a touch-free plan's late step that never comes: a constant grip


class PinchLiftExpert(Expert):
    """Subclasses give `grasp_points()` (world xyz per hand) and `half_width`. Touch-free: a constant
    grip `grip` (N per finger) for the whole episode."""

    half_width = 0.03
    start_grip = GRIP_START  # N per finger, before any touch reading
    default_plan: ClassVar[dict[str, float]] = {
        "grip": GRIP_START,
        "late_grip": GRIP_START,
        "late_step": NEVER,
        "ramp": 30.0,
    }

    @classmethod
    def touch_free_grid(cls) -> list[dict[str, float]]:
        base = dict(cls.default_plan)
        constant = [{**base, "grip": g, "late_grip": g} for g in (4.0, 5.0, 7.0, 9.0, 12.0, 16.0)]
        schedules = [
            {**base, "late_grip": g, "late_step": float(t), "ramp": r}
            for g in (12.0, 17.0, 22.0)
            for t in range(50, 141, 15)
            for r in (30.0, 90.0)
        ]
        return constant + schedules

    def grasp_points(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def setup(self) -> None:
        self.points = self.grasp_points()
        self.grip = dict.fromkeys(self.points, self.start_grip if self.reactive else self.params["grip"])
        self.lift, self.speed, self.hold_until = 0.0, 0.0, 0
        self.last_shear: dict[str, float | None] = dict.fromkeys(self.points)

    def react(self, obs: dict[str, Any]) -> None:
        if self.t <= T_CLOSE:
            return
        for hand in self.points:
            shear = carried_shear(obs["tactile"], hand)
            # Lift-off moves the whole (empty) weight, which the start grip holds: the rule follows
            # the load once the object is up.
            held, last = self.lift >= LIFT_TOP, self.last_shear[hand]
            growth = max(shear - last, 0.0) if last is not None else 0.0
            self.last_shear[hand] = shear if held else None
            grip = (
                max(self.grip[hand], SHEAR_GAIN * (shear + growth) + GRIP_MARGIN) if held else self.grip[hand]
            )
            if load_slip(obs["tactile"], hand) > SLIP_THRESHOLD:
                grip *= GRIP_GAIN
                self.hold_until = self.t + BLOCK  # a block back down, while the grip catches up
            self.grip[hand] = round(min(grip, GRIP_MAX), 1)  # 0.1 N steps: noise alone is no reaction

    def scheduled_grip(self, t: int) -> float:
        """The touch-free plan's grip (N per finger) at step t."""
        p = self.params
        return p["grip"] + (p["late_grip"] - p["grip"]) * ramp(t, p["late_step"], p["late_step"] + p["ramp"])

    def plan(self, t: int) -> np.ndarray:
        if not self.reactive:
            self.grip = dict.fromkeys(self.points, self.scheduled_grip(t))
        if t < self.hold_until:  # back to where the slipping object is
            self.lift, self.speed = max(self.lift - LIFT_RATE, 0.0), 0.0
        elif t >= T_CLOSE:  # accelerate gently: a jerk adds inertial load the grip was not set for
            self.speed = min(self.speed + LIFT_RATE / 3, LIFT_RATE)
            self.lift = min(self.lift + self.speed, LIFT_TOP)
        action = np.concatenate([hand_action(h, HOME[h], 0.0) for h in ("lh", "rh")])
        for hand, point in self.points.items():
            palm = point + np.array([0.0, 0.0, TIP_BELOW_PALM])
            above = palm + np.array([0.0, 0.0, 0.05])
            pos = above + (palm - above) * ramp(t, 4, T_APPROACH) + np.array([0.0, 0.0, self.lift])
            if t < 4:
                pos = HOME[hand] + (above - HOME[hand]) * ramp(t, 0, 4)
            contact = CONTACT_CLOSURE - self.half_width
            squeeze = contact + self.grip[hand] / FINGER_KP
            closure = 0.005 + (squeeze - 0.005) * ramp(t, T_APPROACH, T_CLOSE)
            action[HAND_SLICE[hand]] = hand_action(hand, pos, closure)
        return action


@register_expert("lift_can")
class LiftCanExpert(PinchLiftExpert):
    half_width = 0.03

    def grasp_points(self) -> dict[str, np.ndarray]:
        can = self.env.privileged()["can_pos"]
        return {"rh": can + np.array([0.0, 0.0, 0.01])}


@register_expert("lift_bar")
class LiftBarExpert(PinchLiftExpert):
    half_width = 0.015
    start_grip = 4.0  # the light bar's half weight at the lowest friction, well below its crush grip
    default_plan: ClassVar[dict[str, float]] = {**PinchLiftExpert.default_plan, "grip": 4.0, "late_grip": 4.0}

    def grasp_points(self) -> dict[str, np.ndarray]:
        bar = self.env.privileged()["bar_pos"]
        return {"lh": bar + np.array([-GRASP_X, 0.0, 0.0]), "rh": bar + np.array([GRASP_X, 0.0, 0.0])}
