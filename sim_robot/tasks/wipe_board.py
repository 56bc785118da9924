"""Wipe a standing board with the right index fingertip, keeping the contact force inside a band.

The board's face position (±10 mm) and yaw tilt (±5°) are hidden: along the 14 cm stroke the face moves
by up to ±16 mm, so a fixed finger target leaves the band; the index pad's touch tracks it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import Outcome, Task

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

BOARD_X = 0.15
FACE_Y = 0.006  # m: the nominal face (index side) position; the board is 1 cm thick
FORCE_BAND = (1.5, 6.0)  # N on the index pad
STROKE = (-0.07, 0.07)  # m along x, relative to the board centre
STROKE_START, STROKE_STEPS = 20, 60
MIN_IN_BAND = 0.85  # fraction of stroke steps
SMOOTH = 5  # steps in the force average
FACE_RANGE = 0.010  # m: hidden face position along y, uniform ±
TILT_RANGE_DEG = 5.0  # hidden yaw tilt, uniform ±


@register_task
@dataclass
class WipeBoard(Task):
    name: str = "wipe_board"
    instruction: str = "wipe the board with the right index finger, pressing evenly"
    max_steps: int = STROKE_START + STROKE_STEPS + 5
    decisive: ClassVar[str] = "face_offset_y"  # the hidden variable success is studied against

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        offset = rng.uniform(-FACE_RANGE, FACE_RANGE)
        tilt = np.deg2rad(rng.uniform(-TILT_RANGE_DEG, TILT_RANGE_DEG))
        physics.set_pose(
            "board", [BOARD_X, FACE_Y - 0.005 + offset, 0.04], [np.cos(tilt / 2), 0.0, 0.0, np.sin(tilt / 2)]
        )
        physics.reset()
        self.hidden = {"face_offset_y": offset, "tilt_rad": tilt}
        self._in_band, self._counted, self._high, self._recent = 0, 0, 0, []

    def force(self, physics: Physics) -> float:
        return physics.contact_force(physics.geom_ids("rh_index_pad"), physics.geom_ids("board"))

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        if STROKE_START + 3 <= step < STROKE_START + STROKE_STEPS:
            self._recent = (self._recent + [self.force(physics)])[-SMOOTH:]
            f = float(np.mean(self._recent))  # a force gauge's low-pass: sliding contact chatters
            self._counted += 1
            self._in_band += FORCE_BAND[0] <= f <= FORCE_BAND[1]
            self._high += f > FORCE_BAND[1]
        if step + 1 < self.max_steps:
            return Outcome()
        share = self._in_band / max(self._counted, 1)
        self.hidden["in_band_share"] = share
        if share >= MIN_IN_BAND:
            return Outcome(success=True)
        too_hard = self._high > (self._counted - self._in_band) / 2
        return Outcome(failure="pressed_too_hard" if too_hard else "lost_contact")

    def probe_targets(self, step: int) -> dict[str, float]:
        """The board's hidden pose (not the in-band share the episode's end adds to `hidden`)."""
        return {"face_offset_y": self.hidden["face_offset_y"], "tilt_rad": self.hidden["tilt_rad"]}

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        return {"index_force": self.force(physics), **self.hidden}
