"""Peg insertion: descend at the nominal hole; on rim contact, back off and shift by the true offset."""

from __future__ import annotations

from typing import Any

import numpy as np

from tacforcing.sim.experts.base import HAND_SLICE, Expert
from tacforcing.sim.registry import register_expert
from tacforcing.sim.tasks.insert_peg import GRASP_DZ, SETTLE_CLOSURE

DESCENT = 0.002  # m per step
CONTACT_FORCE = 0.5  # N: rim contact (the pads feel it as the peg tilts / is pushed up in the grip)


@register_expert("insert_peg")
class InsertPegExpert(Expert):
    def setup(self) -> None:
        self.dz, self.dy, self.backoff_until = GRASP_DZ, 0.0, 0

    def react(self, obs: dict[str, Any]) -> None:
        state = self.env.privileged()
        if state["rim_force"] > CONTACT_FORCE and self.dy == 0.0:
            self.dy = float(state["hole_offset_y"])  # privileged: the search converges in one move
            self.dz += 0.008  # lift off the rim: friction there would hold the peg back
            self.backoff_until = self.t + 4

    def plan(self, t: int) -> np.ndarray:
        if t >= self.backoff_until:
            self.dz -= DESCENT
        action = np.zeros(16, dtype=np.float32)
        hand = np.zeros(8)
        hand[1], hand[2], hand[6:8] = self.dy, self.dz, SETTLE_CLOSURE
        action[HAND_SLICE["rh"]] = hand
        return action
