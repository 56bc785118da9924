"""Insert a peg held in the right hand into a hole whose offset along the grasp axis is hidden.

The offset (up to 4 mm) is below what a 64-pixel camera resolves; touching the rim reveals it. The
peg starts in the hand, so the first contact comes early in the first chunk; pushing on the rim
for long jams the peg (the insertion has a deadline, as a real cycle time would)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import Outcome, Task

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

NOMINAL_HOLE = np.array([0.15, 0.0])
HOLE_TOP = 0.03
INSERT_DEPTH = 0.015  # success: peg bottom this far below the hole's top
JAM_FORCE = 40.0  # N between peg and hole block
OFFSET_RANGE = 0.004  # m: hidden hole offset along the grasp axis, uniform ±
PEG_HALF = 0.03
HOLE_CLEARANCE = 0.00075  # m per side between the peg (10 mm square) and the hole (11.5 mm)
MAX_PEG_TILT = 0.2  # rad: a peg in the hole cannot lean further than this
GRASP_DZ = -0.105  # right wrist height offset that holds the peg 1.5 cm above the hole
GRASP_CLOSURE = 0.047
SETTLE_CLOSURE = GRASP_CLOSURE + 10.0 / 500.0  # 10 N per finger


@register_task("insert_peg")
@dataclass
class InsertPeg(Task):
    name: str = "insert_peg"
    scene: str = "insert_peg"
    instruction: str = "insert the peg into the hole"
    max_steps: int = 36  # the cycle time: one informed attempt fits, a blind search does not

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        offset = rng.uniform(-OFFSET_RANGE, OFFSET_RANGE)
        physics.model.body_pos[physics.model.body("hole").id, :2] = NOMINAL_HOLE + [0.0, offset]
        physics.reset()
        q = np.zeros(16)
        q[8 + 2], q[8 + 6 : 8 + 8] = GRASP_DZ, GRASP_CLOSURE
        physics.set_hand_qpos(q)
        adr = physics.model.joint("peg").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [NOMINAL_HOLE[0], 0.0, 0.25 + GRASP_DZ - 0.07]
        physics.forward()
        q[8 + 6 : 8 + 8] = SETTLE_CLOSURE
        for _ in range(3):  # let the grip settle before the episode starts
            physics.control_step(q)
        self.hidden = {"hole_offset_y": offset}

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        block = physics.body_geom_ids("hole")
        if physics.contact_force(physics.geom_ids("peg"), block) > JAM_FORCE:
            return Outcome(failure="jammed")
        if self.inserted(physics):
            return Outcome(success=True)
        if step + 1 >= self.max_steps:
            return Outcome(failure="not_inserted")
        return Outcome()

    def inserted(self, physics: Physics) -> bool:
        """The peg stands upright inside the hole, held, its bottom INSERT_DEPTH below the top: a
        dropped peg lying on the table is low too, but neither upright, over the hole nor held."""
        pos, axis = physics.body_pos("peg"), physics.body_mat("peg")[:, 2]
        hole = physics.body_pos("hole")[:2]
        inside = np.abs(pos[:2] - hole).max() < HOLE_CLEARANCE
        deep = pos[2] - PEG_HALF < HOLE_TOP - INSERT_DEPTH
        return bool(inside and deep and axis[2] > np.cos(MAX_PEG_TILT) and self.held(physics))

    def held(self, physics: Physics) -> bool:
        """Both right pads touch the peg: an insertion is placed, not dropped."""
        peg = physics.geom_ids("peg")
        return all(
            physics.contact_force(physics.geom_ids(f"rh_{f}_pad"), peg) > 0.1 for f in ("thumb", "index")
        )

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        rim = physics.contact_force(physics.geom_ids("peg"), physics.body_geom_ids("hole"))
        return {"peg_pos": physics.body_pos("peg"), "rim_force": rim, **self.hidden}
