"""Grasp-and-lift experts (lift_can, lift_bar): start with a light pinch, tighten on slip."""

from __future__ import annotations

from typing import Any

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
    max_slip,
    ramp,
)
from tacforcing.sim.spec import BLOCK

T_APPROACH, T_CLOSE = 12, 18  # steps: reach the grasp pose, then finish closing
LIFT_RATE = 0.004  # m per control step
LIFT_TOP = 0.11
GRIP_START = 2.0  # N per finger: safe for the lightest object
GRIP_GAIN = 1.7  # grip multiplier per block with slip


class PinchLiftExpert(Expert):
    """Subclasses give `grasp_points()` (world xyz per hand), `half_width` and the crush limit."""

    half_width = 0.03

    def grasp_points(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def setup(self) -> None:
        self.points = self.grasp_points()
        self.crush = float(self.env.privileged()["crush_limit"])
        self.grip = dict.fromkeys(self.points, GRIP_START)
        self.lift, self.hold_until = 0.0, 0

    def react(self, obs: dict[str, Any]) -> None:
        if self.t <= T_CLOSE:
            return
        for hand in self.points:
            if max_slip(obs, hand) > SLIP_THRESHOLD:
                self.grip[hand] = min(self.grip[hand] * GRIP_GAIN, 0.8 * self.crush)
                self.hold_until = self.t + BLOCK  # pause the lift while the grip catches up

    def plan(self, t: int) -> np.ndarray:
        if t >= T_CLOSE and t >= self.hold_until:
            self.lift = min(self.lift + LIFT_RATE, LIFT_TOP)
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


class LiftCanExpert(PinchLiftExpert):
    half_width = 0.03

    def grasp_points(self) -> dict[str, np.ndarray]:
        can = self.env.privileged()["can_pos"]
        return {"rh": can + np.array([0.0, 0.0, 0.01])}


class LiftBarExpert(PinchLiftExpert):
    half_width = 0.015

    def grasp_points(self) -> dict[str, np.ndarray]:
        bar = self.env.privileged()["bar_pos"]
        return {"lh": bar + np.array([-0.12, 0.0, 0.0]), "rh": bar + np.array([0.12, 0.0, 0.0])}
