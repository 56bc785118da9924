"""Peg insertion: descend at the nominal hole; on rim contact, felt by touch, back off and shift.

The trigger is touch alone: when the rim stops the peg, the pads' shear along the finger turns from
carrying the peg's weight (negative) to pushing it up (positive). The shift is the hole's true offset
(privileged): the pads' asymmetric shear and pressure centroids carry it (`touch_study` measures how
well). Touch-free plans never react: they descend at a chosen aim, optionally wiggling along the
grasp axis (a blind search; the socket's height is unknown, so a search cannot wait for it).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tacforcing.sim.experts.base import HAND_SLICE, Expert
from tacforcing.sim.registry import register_expert
from tacforcing.sim.tasks.insert_peg import SETTLE_CLOSURE, START_DZ
from tacforcing.sim.touch import PADS_OF_HAND, pad_summary

DESCENT = 0.0008  # m per step: slow enough that a block's delay on the rim does not jam
RIM_SHEAR = 0.5  # N: the pads' summed shear along the finger above this means the rim pushes back
BACKOFF = 0.008  # m: lift off the rim before shifting (friction there would hold the peg back)


def rim_contact(tactile: np.ndarray) -> bool:
    s = pad_summary(tactile)
    return float(sum(s[p, 2] for p in PADS_OF_HAND["rh"])) > RIM_SHEAR


@register_expert("insert_peg")
class InsertPegExpert(Expert):
    default_plan: ClassVar[dict[str, float]] = {"aim_y": 0.0, "wiggle": 0.0, "period": 10.0}

    @classmethod
    def touch_free_grid(cls) -> list[dict[str, float]]:
        base = dict(cls.default_plan)
        aims = [{**base, "aim_y": float(y)} for y in np.linspace(-0.005, 0.005, 11)]
        wiggles = [
            {**base, "wiggle": a, "period": p} for a in (0.0015, 0.003, 0.005) for p in (4.0, 8.0, 16.0, 32.0)
        ]
        return aims + wiggles

    def setup(self) -> None:
        self.dz, self.dy, self.backoff_until, self.shifted = START_DZ, 0.0, 0, False

    def react(self, obs: dict[str, Any]) -> None:
        if not self.shifted and rim_contact(obs["tactile"]):
            self.dy = float(self.env.privileged()["hole_offset_y"])  # one move: the search converges
            self.dz += BACKOFF
            self.backoff_until, self.shifted = self.t + 4, True

    def plan(self, t: int) -> np.ndarray:
        if t >= self.backoff_until:
            self.dz -= DESCENT
        y = self.dy if self.reactive else self._wiggle(t)
        hand = np.zeros(8)
        hand[1], hand[2], hand[6:8] = y, self.dz, SETTLE_CLOSURE
        action = np.zeros(16, dtype=np.float32)
        action[HAND_SLICE["rh"]] = hand
        return action

    def _wiggle(self, t: int) -> float:
        p = self.params
        return p["aim_y"] + p["wiggle"] * np.sin(2 * np.pi * t / p["period"])
