"""Grasp-and-lift experts (lift_can, lift_bar): start with a light pinch, tighten on slip.

The plan (where to grasp) uses privileged object poses; the reaction uses only touch: at a block
boundary, a hand whose pads report slip faster than SLIP_THRESHOLD tightens its grip by GRIP_GAIN and
the hand goes back down for a block while the grip catches up, then accelerates again."""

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
from tacforcing.sim.touch import slip_speed

T_APPROACH, T_CLOSE = 12, 18  # steps: reach the grasp pose, then finish closing
LIFT_RATE = 0.004  # m per control step
LIFT_TOP = 0.11
GRIP_START = 0.4  # N per finger: below what the lightest object needs to be crushed
GRIP_GAIN = 1.5  # grip multiplier per block with slip: below every object's crush / hold ratio
GRIP_MAX = 24.0  # N: the finger servos' force limit


class PinchLiftExpert(Expert):
    """Subclasses give `grasp_points()` (world xyz per hand) and `half_width`. Touch-free: a constant
    grip `grip` (N per finger) for the whole episode."""

    half_width = 0.03
    default_plan: ClassVar[dict[str, float]] = {"grip": GRIP_START}

    @classmethod
    def touch_free_grid(cls) -> list[dict[str, float]]:
        return [{"grip": float(g)} for g in np.geomspace(0.4, 20.0, 18)]

    def grasp_points(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def setup(self) -> None:
        self.points = self.grasp_points()
        self.grip = dict.fromkeys(self.points, GRIP_START if self.reactive else self.params["grip"])
        self.lift, self.speed, self.hold_until = 0.0, 0.0, 0

    def react(self, obs: dict[str, Any]) -> None:
        if self.t <= T_CLOSE:
            return
        for hand in self.points:
            if slip_speed(obs["tactile"], hand) > SLIP_THRESHOLD:
                self.grip[hand] = min(self.grip[hand] * GRIP_GAIN, GRIP_MAX)
                self.hold_until = self.t + BLOCK  # a block back down, while the grip catches up

    def plan(self, t: int) -> np.ndarray:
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

    def grasp_points(self) -> dict[str, np.ndarray]:
        bar = self.env.privileged()["bar_pos"]
        return {"lh": bar + np.array([-GRASP_X, 0.0, 0.0]), "rh": bar + np.array([GRASP_X, 0.0, 0.0])}
