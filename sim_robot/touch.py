"""Summary quantities of the fingertip maps, the ones experts react to and policies can learn.

Numpy only: experts, the touch → correction study and tests read the same numbers from the same
(4, 5, 16, 16) observation a policy gets (channels in `spec.TACTILE_CHANNELS`).
"""

from __future__ import annotations

import numpy as np

from tacforcing.sim.spec import FINGERTIPS, TACTILE_PITCH, TACTILE_RES

NORMAL, SHEAR_X, SHEAR_Y, SLIP_X, SLIP_Y = range(5)
_CENTRES = (np.arange(TACTILE_RES) - (TACTILE_RES - 1) / 2) * TACTILE_PITCH
PADS_OF_HAND = {"lh": (0, 1), "rh": (2, 3)}
FEATURES = ("normal_n", "shear_x_n", "shear_y_n", "slip_x_mps", "slip_y_mps", "centroid_x_m", "centroid_y_m")


def pad_summary(maps: np.ndarray) -> np.ndarray:
    """(4, 7) per pad: total normal force, total shear x / y (N), load-weighted slip x / y (m/s),
    and the pressure centroid x / y (m from the pad centre); zeros where a pad feels nothing."""
    total = maps[:, NORMAL].sum(axis=(1, 2))  # noise is zero-mean: summing it unclipped keeps it unbiased
    normal = np.clip(maps[:, NORMAL], 0.0, None)
    w = normal / np.maximum(normal.sum(axis=(1, 2)), 1e-9)[:, None, None]
    return np.stack(
        [
            total,
            maps[:, SHEAR_X].sum(axis=(1, 2)),
            maps[:, SHEAR_Y].sum(axis=(1, 2)),
            (w * maps[:, SLIP_X]).sum(axis=(1, 2)),
            (w * maps[:, SLIP_Y]).sum(axis=(1, 2)),
            (w.sum(axis=2) * _CENTRES).sum(axis=1),
            (w.sum(axis=1) * _CENTRES).sum(axis=1),
        ],
        axis=1,
    )


def slip_speed(maps: np.ndarray, hand: str) -> float:
    """The hand's largest load-weighted slip speed over its two pads (m/s)."""
    s = pad_summary(maps)
    return float(max(np.hypot(s[p, 3], s[p, 4]) for p in PADS_OF_HAND[hand]))


def load_slip(maps: np.ndarray, hand: str) -> float:
    """The hand's largest load-weighted slip speed along the fingers (m/s): the direction a held
    object's weight pulls; sideways slip (a swinging object) does not mean the grip is too light."""
    s = pad_summary(maps)
    return float(max(abs(s[p, 4]) for p in PADS_OF_HAND[hand]))


def carried_shear(maps: np.ndarray, hand: str) -> float:
    """The load one pad of the hand carries along the fingers (N): the mean |shear y| of its two pads."""
    s = pad_summary(maps)
    return float(np.mean([abs(s[p, 2]) for p in PADS_OF_HAND[hand]]))


def grip_force(maps: np.ndarray, hand: str) -> float:
    """The hand's pinch force (N): the smaller of its two pads' total normal force."""
    s = pad_summary(maps)
    return float(min(s[p, 0] for p in PADS_OF_HAND[hand]))


def pad_force(maps: np.ndarray, fingertip: str) -> float:
    """One pad's total normal force (N)."""
    return float(maps[FINGERTIPS.index(fingertip), NORMAL].sum())


def feature_vector(maps: np.ndarray) -> np.ndarray:
    """(28,) the summaries of all four pads, flattened: the touch study's regressors."""
    return pad_summary(maps).ravel()
