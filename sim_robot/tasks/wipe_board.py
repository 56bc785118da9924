"""Polish a standing board with the right index pad, back and forth, while its polish sets.

The pad scrubs a 4 cm stroke along a long board, there and back once per chunk, at a place along the
board drawn per episode (seen: the hand is in view), and the drag it feels (the friction force along
the board from MuJoCo's contact solution at the end of each control step, averaged over DRAG_WINDOW
steps) must stay inside DRAG_BAND: a lighter wipe leaves the board dull, a heavier one smears the
polish. At a hidden step drawn from STICKY_ONSET (the second or third chunk) the polish sets over
STICKY_STEPS steps: the board's friction rises from BASE_FRICTION to a hidden STICKY_FRICTION, so the
press that keeps the drag in the band on the fresh polish drags 3.5-5 times harder on the set one,
and no one press holds both. The board stands on an easel that sways across it (SWAY_MM, a random
process of the seed): it moves the pad by more than the set polish does. Nothing shows the polish to
the cameras or to proprioception: the board looks the same and its ends lie outside the wrist
camera's view, the wrist channels read the flange (before the compliant mount, which alone gives
under the drag), and the episode starts already scrubbing (one stroke cycle runs in `reset`), so a
chunk start looks like every other.

Success: the windowed drag inside the band on at least MIN_IN_BAND of the steps from the first full
window on. Failures: `smeared` (the steps out of the band mostly above it) or `wiped_too_lightly`
(mostly below); the episode ends as soon as more steps are out of the band than success allows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from tacforcing.sim.registry import register_task
from tacforcing.sim.tasks.base import FillSchedule, Outcome, Task, WindowedForce
from tacforcing.sim.touch import SHEAR_X, SHEAR_Y

if TYPE_CHECKING:
    from tacforcing.sim.physics import Physics

MAX_STEPS = 200
STROKE = (-0.02, 0.02)  # m: the stroke's two ends along x, from its centre
STROKE_CENTRE = 0.03  # m: where along the board the stroke runs, uniform ± (seen, not hidden)
STROKE_PERIOD = 50  # control steps for there and back: every chunk starts at the stroke's start
WIPE_DZ = -0.12  # wrist height offset that puts the pads at the board's mid height
CONTACT_CLOSURE = 0.046  # index closure at which the pad touches the face (palm at y = 0)
BASE_FRICTION = 0.1  # the fresh polish (the board has contact priority: its friction alone acts)
STICKY_FRICTION = (0.35, 0.5)  # the set polish, uniform
STICKY_ONSET = (50, 140)  # control step the polish starts to set, uniform integer (inclusive)
STICKY_STEPS = 30  # steps over which the friction rises, linearly
DRAG_BAND = (0.4, 1.2)  # N: the windowed drag on the index pad
DRAG_WINDOW = 10  # control steps in the drag's mean (a third of a second)
MIN_IN_BAND = 0.93  # share of the steps from the first full window on (13 of 191 may miss)
INDEX_PAD = 3  # rh_index in FINGERTIPS
NOMINAL_PRESS = 0.0171  # m of closure past contact: drag 0.7 N on the fresh polish
BOARD_POS = np.array([0.15, 0.001, 0.04])  # the board's centre in the scene
SWAY_MM = 1.0  # the easel's sway across the board (y): its standard deviation, mm
SWAY_MEMORY = 0.5  # per control step (a first-order random process: it forgets in about 2 steps)


def stroke_x(t: float, centre: float) -> float:
    """The wrist's x offset from home at control step t: a triangle profile about `centre`, at its
    STROKE[0] end at every chunk start."""
    phase = (t % STROKE_PERIOD) / STROKE_PERIOD
    return centre + STROKE[0] + (STROKE[1] - STROKE[0]) * (1.0 - abs(2.0 * phase - 1.0))


def scrub_action(t: float, closure: float, centre: float) -> np.ndarray:
    """Both hands' commands at step t: the right hand on the stroke pressing `closure`, the left idle."""
    action = np.zeros(16, dtype=np.float32)
    action[8], action[10], action[15] = stroke_x(t, centre), WIPE_DZ, closure
    return action


def pad_drag(tactile: np.ndarray) -> float:
    """The index pad's drag (N) as its map reads it: the size of the total shear on it."""
    return float(np.hypot(tactile[INDEX_PAD, SHEAR_X].sum(), tactile[INDEX_PAD, SHEAR_Y].sum()))


def board_drag(physics: Physics) -> float:
    """The friction force (N) between the index pad and the board, from MuJoCo's contact solution:
    the part of their summed contact force along the board's face (its normal is y)."""
    import mujoco  # tasks stay import-light: the registry lists them without MuJoCo

    pad, board = physics.geom_ids("rh_index_pad"), physics.geom_ids("board")
    total, f6 = np.zeros(3), np.zeros(6)
    for i in range(physics.data.ncon):
        c = physics.data.contact[i]
        if (c.geom1 in pad and c.geom2 in board) or (c.geom2 in pad and c.geom1 in board):
            mujoco.mj_contactForce(physics.model, physics.data, i, f6)
            total += c.frame.reshape(3, 3).T @ f6[:3]
    return float(np.hypot(total[0], total[2]))


def sway(rng: np.random.Generator, steps: int) -> np.ndarray:
    """The easel's sway across the board (m) per control step: stationary, SWAY_MM standard deviation."""
    kick = rng.standard_normal(steps) * SWAY_MM * 1e-3 * np.sqrt(1.0 - SWAY_MEMORY**2)
    out = np.empty(steps)
    out[0] = rng.standard_normal() * SWAY_MM * 1e-3
    for t in range(1, steps):
        out[t] = SWAY_MEMORY * out[t - 1] + kick[t]
    return out


@register_task
@dataclass
class WipeBoard(Task):
    name: str = "wipe_board"
    instruction: str = "polish the board with the right index finger, keeping an even drag"
    max_steps: int = MAX_STEPS
    decisive: ClassVar[str] = "sticky_onset"  # the hidden variable success is studied against

    def reset(self, physics: Physics, rng: np.random.Generator) -> None:
        rise = (STICKY_FRICTION[0] - BASE_FRICTION, STICKY_FRICTION[1] - BASE_FRICTION)
        self.sticky = FillSchedule.draw(
            rng, rise, STICKY_ONSET, STICKY_STEPS
        )  # friction flows in like a fill
        self.sway = sway(rng, STROKE_PERIOD + self.max_steps)
        self.centre = float(rng.uniform(-STROKE_CENTRE, STROKE_CENTRE))
        physics.set_friction("board", BASE_FRICTION)
        physics.reset()
        q = scrub_action(0, CONTACT_CLOSURE, self.centre).astype(np.float64)
        physics.set_hand_qpos(q)
        for t in range(STROKE_PERIOD):  # one stroke cycle: step 0 is a chunk start like the others
            self._place_board(physics, t - STROKE_PERIOD)
            physics.control_step(scrub_action(t, CONTACT_CLOSURE + NOMINAL_PRESS, self.centre))
        self.hidden = {
            "sticky_friction": BASE_FRICTION + self.sticky.mass,
            "sticky_onset": float(self.sticky.onset),
        }
        self._drag = WindowedForce(DRAG_WINDOW)
        self._low = self._high = 0

    def friction(self, step: int) -> float:
        """The board's friction during control step `step`."""
        return BASE_FRICTION + self.sticky.added_mass(step)

    def before_step(self, physics: Physics, step: int) -> None:
        physics.set_friction("board", self.friction(step))
        self._place_board(physics, step)

    def _place_board(self, physics: Physics, step: int) -> None:
        """The board where the easel's sway has it during control step `step` (from -STROKE_PERIOD)."""
        physics.set_pose("board", BOARD_POS + [0.0, self.sway[step + STROKE_PERIOD], 0.0])

    def evaluate(self, physics: Physics, step: int) -> Outcome:
        drag = self._drag.add(board_drag(physics))
        if step >= DRAG_WINDOW - 1:
            self._low += drag < DRAG_BAND[0]
            self._high += drag > DRAG_BAND[1]
        allowed = (1.0 - MIN_IN_BAND) * (self.max_steps - DRAG_WINDOW + 1)
        if self._low + self._high > allowed:
            return Outcome(failure="smeared" if self._high >= self._low else "wiped_too_lightly")
        if step + 1 >= self.max_steps:
            return Outcome(success=True)
        return Outcome()

    def revealed(self, step: int) -> bool:
        return step >= self.sticky.onset

    def probe_targets(self, step: int) -> dict[str, float]:
        """What decides the press at `step`: the board's friction then."""
        return {"friction": self.friction(step)}

    def privileged(self, physics: Physics) -> dict[str, np.ndarray | float]:
        friction = float(physics.model.geom_friction[physics.model.geom("board").id, 0])
        return {"friction": friction, "stroke_centre": self.centre, **self.hidden}
