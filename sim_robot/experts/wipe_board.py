"""Wiping: straddle the board, press the index pad, stroke along x, trim the press every block."""

from __future__ import annotations

from typing import Any

import numpy as np

from tacforcing.sim.experts.base import CONTACT_CLOSURE, FINGER_KP, HAND_SLICE, Expert, ramp
from tacforcing.sim.registry import register_expert
from tacforcing.sim.tasks.wipe_board import STROKE, STROKE_START, STROKE_STEPS

WIPE_DZ = -0.12  # wrist height offset that puts the pads at the board's mid height
TARGET_FORCE = 3.5  # N, middle of the band
NOMINAL_CLOSURE = CONTACT_CLOSURE + TARGET_FORCE / FINGER_KP  # face at y = 0 (nominal board)


@register_expert("wipe_board")
class WipeBoardExpert(Expert):
    def setup(self) -> None:
        self.closure, self.forces = NOMINAL_CLOSURE, []

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        self.forces = (self.forces + [float(self.env.privileged()["index_force"])])[-5:]
        return super().act(obs)

    def react(self, obs: dict[str, Any]) -> None:
        if self.t < STROKE_START:
            return
        force = float(np.mean(self.forces))  # the block's mean: single samples chatter while sliding
        # Proportional trim towards the band's middle (the index servo is a spring of FINGER_KP).
        self.closure += 0.8 * (TARGET_FORCE - force) / FINGER_KP

    def plan(self, t: int) -> np.ndarray:
        x = STROKE[0] + (STROKE[1] - STROKE[0]) * ramp(t, STROKE_START, STROKE_START + STROKE_STEPS)
        hand = np.zeros(8)
        hand[0] = x * ramp(t, 0, 8)
        hand[2] = WIPE_DZ * ramp(t, 0, 12)
        hand[7] = self.closure * ramp(t, 12, STROKE_START)
        action = np.zeros(16, dtype=np.float32)
        action[HAND_SLICE["rh"]] = hand
        return action
