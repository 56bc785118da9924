"""Wiping: straddle the board, press the index pad, stroke along x, trim the press every block.

The trim uses touch alone: the index pad's total normal force in the frame at the block boundary
(the same frame a policy gets), fed back proportionally towards the middle of the force band.
Touch-free plans press at one constant closure for the whole stroke.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tacforcing.sim.experts.base import CONTACT_CLOSURE, FINGER_KP, HAND_SLICE, Expert, ramp
from tacforcing.sim.registry import register_expert
from tacforcing.sim.tasks.wipe_board import FACE_Y, STROKE, STROKE_START, STROKE_STEPS
from tacforcing.sim.touch import pad_force

WIPE_DZ = -0.12  # wrist height offset that puts the pads at the board's mid height
TARGET_FORCE = 3.75  # N, middle of the band
NOMINAL_CLOSURE = CONTACT_CLOSURE - FACE_Y + TARGET_FORCE / FINGER_KP  # the nominal board's face
TRIM_GAIN = 0.8  # of the force error, per block


@register_expert("wipe_board")
class WipeBoardExpert(Expert):
    default_plan: ClassVar[dict[str, float]] = {"press": 0.0}

    @classmethod
    def touch_free_grid(cls) -> list[dict[str, float]]:
        return [{"press": float(p)} for p in np.linspace(-0.012, 0.012, 25)]

    def setup(self) -> None:
        self.closure = NOMINAL_CLOSURE + (0.0 if self.reactive else self.params["press"])

    def react(self, obs: dict[str, Any]) -> None:
        if self.t < STROKE_START:
            return
        # Proportional trim towards the band's middle (the index servo is a spring of FINGER_KP); out
        # of contact the same law moves the pad 6 mm closer per block, a search towards the board.
        self.closure += TRIM_GAIN * (TARGET_FORCE - pad_force(obs["tactile"], "rh_index")) / FINGER_KP

    def plan(self, t: int) -> np.ndarray:
        x = STROKE[0] + (STROKE[1] - STROKE[0]) * ramp(t, STROKE_START, STROKE_START + STROKE_STEPS)
        hand = np.zeros(8)
        hand[0] = x * ramp(t, 0, 8)
        hand[2] = WIPE_DZ * ramp(t, 0, 12)
        hand[7] = self.closure * ramp(t, 12, STROKE_START)
        action = np.zeros(16, dtype=np.float32)
        action[HAND_SLICE["rh"]] = hand
        return action
