"""Peg insertion: descend at the nominal hole; on rim contact, felt by touch, back off and shift.

Touch alone decides: when the rim stops the peg, the pads' shear along the finger turns from
carrying the peg's weight (negative) to pushing it up (positive); which side of the peg the rim
holds shows in the two pads' pressure centroids (the rim tilts the peg in the grasp: the thumb's
centroid moves one way, the index's the other). Touch gives that side reliably but the distance
poorly, so the expert searches: the hole lies in an interval of offsets, each contact halves it on
the side touch names, and the peg tries again at the middle. Touch-free plans never react: they
descend at a chosen aim, optionally wiggling along the grasp axis (a blind search; the socket's
height is unknown, so a search cannot wait for it).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tacforcing.sim.experts.base import HAND_SLICE, Expert
from tacforcing.sim.registry import register_expert
from tacforcing.sim.tasks.insert_peg import HOLE_CLEARANCE, OFFSET_RANGE, SETTLE_CLOSURE, START_DZ
from tacforcing.sim.touch import FEATURES, PADS_OF_HAND, pad_summary

DESCENT = 0.0008  # m per step: slow enough that a block's delay on the rim does not jam
RIM_SHEAR = 0.5  # N: the pads' summed shear along the finger above this means the rim pushes back
BACKOFF = 0.008  # m: lift off the rim before shifting (friction there would hold the peg back)


CENTROID_Y = FEATURES.index("centroid_y_m")


def rim_contact(tactile: np.ndarray) -> bool:
    s = pad_summary(tactile)
    return float(sum(s[p, 2] for p in PADS_OF_HAND["rh"])) > RIM_SHEAR


def hole_side(tactile: np.ndarray) -> float:
    """+1 when the hole lies towards +y of the peg, -1 towards -y: the rim's side, from the tilt it
    gives the peg in the grasp (index centroid minus thumb centroid along the pad's y)."""
    thumb, index = PADS_OF_HAND["rh"]
    s = pad_summary(tactile)
    return 1.0 if s[index, CENTROID_Y] - s[thumb, CENTROID_Y] >= 0.0 else -1.0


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
        self.dz, self.dy, self.backoff_until = START_DZ, 0.0, 0
        self.interval: tuple[float, float] | None = None  # where the hole can still be

    def react(self, obs: dict[str, Any]) -> None:
        if self.t < self.backoff_until or not rim_contact(obs["tactile"]):
            return
        side = hole_side(obs["tactile"])
        lo, hi = self.interval or (-OFFSET_RANGE, OFFSET_RANGE)
        # Missed at dy: the hole is beyond dy by more than the clearance, on the side touch names.
        lo, hi = (
            (max(lo, self.dy + HOLE_CLEARANCE), hi) if side > 0 else (lo, min(hi, self.dy - HOLE_CLEARANCE))
        )
        if lo > hi:  # a misread side earlier: start over from what this contact says
            lo, hi = (
                (self.dy + HOLE_CLEARANCE, OFFSET_RANGE)
                if side > 0
                else (-OFFSET_RANGE, self.dy - HOLE_CLEARANCE)
            )
        self.interval = (lo, hi)
        self.dy = float(np.clip((lo + hi) / 2, -OFFSET_RANGE, OFFSET_RANGE))
        self.dz += BACKOFF
        self.backoff_until = self.t + 4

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
