"""Insert a peg held in the right hand into a socket inside an enclosure, by feel.

The socket's height (so when the descending peg meets it) and its offset along the grasp axis are
hidden; the enclosure hides both from the cameras (it is a picture only: the socket inside moves).
Touching the rim reveals the offset: the pads' shear and pressure centroids shift the opposite way
on the two pads. Pushing on the rim for long jams the peg, and a peg dropped into the socket does
not count: it must be placed upright, held, 15 mm deep. Contact comes in the first three chunks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import Outcome, Task

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

NOMINAL_HOLE = np.array([0.15, 0.0])
INSERT_DEPTH = 0.015  # success: peg bottom this far below the socket's top
JAM_FORCE = 40.0  # N between peg and socket
RIM_TOUCH = 0.5  # N between peg and socket: the peg has met it
OFFSET_RANGE = 0.005  # m: hidden socket offset along the grasp axis, uniform ±
TOP_RANGE = (0.03, 0.09)  # m: hidden height of the socket's top above the table, uniform
WALL_TOP = 0.03  # m: the walls' top above the `hole` body's origin
PEG_HALF = 0.03
HOLE_CLEARANCE = 0.00125  # m per side between the peg (10 mm square) and the hole (12.5 mm)
MAX_PEG_TILT = 0.2  # rad: a peg in the hole cannot lean further than this
START_DZ = -0.025  # right wrist height offset at the start: the peg's bottom 12.5 cm above the table
GRASP_CLOSURE = 0.047
SETTLE_CLOSURE = GRASP_CLOSURE + 10.0 / 500.0  # 10 N per finger
PALM_TO_PEG_BOTTOM = 0.07 + PEG_HALF  # m from the palm centre down to the held peg's bottom


@register_task
@dataclass
class InsertPeg(Task):
    name: str = "insert_peg"
    instruction: str = "insert the peg into the hidden socket by feel"
    max_steps: int = 200
    decisive: ClassVar[str] = "hole_offset_y"  # the hidden variable success is studied against

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        offset = float(rng.uniform(-OFFSET_RANGE, OFFSET_RANGE))
        top = float(rng.uniform(*TOP_RANGE))
        physics.set_pose("hole", [NOMINAL_HOLE[0], NOMINAL_HOLE[1] + offset, top - WALL_TOP])
        physics.reset()
        q = np.zeros(16)
        q[8 + 2], q[8 + 6 : 8 + 8] = START_DZ, GRASP_CLOSURE
        physics.set_hand_qpos(q)
        adr = physics.model.joint("peg").qposadr[0]
        physics.data.qpos[adr : adr + 3] = [NOMINAL_HOLE[0], 0.0, 0.25 + START_DZ - 0.07]
        physics.forward()
        q[8 + 6 : 8 + 8] = SETTLE_CLOSURE
        for _ in range(3):  # let the grip settle before the episode starts
            physics.control_step(q)
        self.hidden = {"hole_offset_y": offset, "socket_top": top}
        self._on_rim: set[int] = set()
        self._side: dict[int, float] = {}  # per step: which way the socket lies from the peg

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        force = physics.contact_force(physics.geom_ids("peg"), physics.body_geom_ids("hole"))
        hole_top = physics.body_pos("hole")[2] + WALL_TOP
        self._side[step] = 1.0 if physics.body_pos("hole")[1] >= physics.body_pos("peg")[1] else -1.0
        if force > RIM_TOUCH and physics.body_pos("peg")[2] - PEG_HALF > hole_top - 0.002:
            self._on_rim.add(step)  # pressing on the rim, not yet inside
        if force > JAM_FORCE:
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
        hole = physics.body_pos("hole")
        inside = np.abs(pos[:2] - hole[:2]).max() < HOLE_CLEARANCE
        deep = pos[2] - PEG_HALF < hole[2] + WALL_TOP - INSERT_DEPTH
        return bool(inside and deep and axis[2] > np.cos(MAX_PEG_TILT) and self.held(physics))

    def held(self, physics: Physics) -> bool:
        """Both right pads touch the peg: an insertion is placed, not dropped."""
        peg = physics.geom_ids("peg")
        return all(
            physics.contact_force(physics.geom_ids(f"rh_{f}_pad"), peg) > 0.1 for f in ("thumb", "index")
        )

    def revealed(self, step: int) -> bool:
        """While the peg presses on the rim: where the offset shows, and where it decides the move."""
        return step in self._on_rim

    def probe_targets(self, step: int) -> dict[str, float]:
        """Where to go next decides every block: the side the socket lies on from the peg (+1 along
        +y), what a rim contact tells and the search needs; the distance the search finds."""
        default = 1.0 if self.hidden["hole_offset_y"] >= 0 else -1.0
        return {"socket_side": self._side.get(step, default)}

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        rim = physics.contact_force(physics.geom_ids("peg"), physics.body_geom_ids("hole"))
        return {"peg_pos": physics.body_pos("peg"), "rim_force": rim, **self.hidden}
