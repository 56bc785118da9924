"""The fingertip sensor's geometry: pad contacts in pad coordinates, spread into patches on the grid.

Pure numpy over all contacts of a control period at once (rows in sampling order); the sensor in
`tactile.py` gathers the rows. Kept apart so the arithmetic can be read, and timed, on its own.
"""

from __future__ import annotations

import numpy as np

from tacforcing.sim.spec import TACTILE_CHANNELS, TACTILE_PITCH, TACTILE_RES

SPREAD = 1.5e-3  # m: Gaussian sigma of the skin's point spread (a little over one pitch)
MIN_FORCE = 1e-6  # N: below this a taxel carries no slip estimate
_CENTRES = (np.arange(TACTILE_RES) - (TACTILE_RES - 1) / 2) * TACTILE_PITCH  # the taxels, per axis
_HALF = TACTILE_RES * TACTILE_PITCH / 2
_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]], _LEVI_CIVITA[[0, 1, 2], [2, 0, 1], [1, 2, 0]] = 1.0, -1.0
_SCALE = np.sqrt(0.5) / SPREAD  # exp(-((c - x) * _SCALE)**2) is the skin's Gaussian
_CENTRES_SCALED = _CENTRES * _SCALE
_THREE = np.arange(3)
_SEGMENT = np.linspace(0.0, 1.0, 5)  # points along a contact's patch, from its point to its group's centre


def pad_rows(
    pad_second: np.ndarray,
    pos: np.ndarray,
    frame: np.ndarray,
    local: np.ndarray,
    cvel: np.ndarray,
    com: np.ndarray,
    pad_pos: np.ndarray,
    pad_mat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Contacts in pad coordinates: (n, 3, 2) point, shear force and slip velocity along pad x and y,
    and (n,) the normal force.

    Per contact: whether the pad is geom2, the point, the contact frame, the solver's force in that
    frame, the (other, pad) bodies' spatial velocities and subtree centres, the pad's pose."""
    force = np.einsum("ni,nij->nj", local, frame.reshape(-1, 3, 3))  # on geom2, world frame
    force = np.where(pad_second[:, None], force, -force)  # force on the pad
    arm = pos[:, None, :] - com
    vel = cvel[:, :, 3:] + np.einsum("ijk,nbj,nbk->nbi", _LEVI_CIVITA, cvel[:, :, :3], arm)  # ω × arm
    world = np.stack([pos - pad_pos, force, vel[:, 0] - vel[:, 1]], axis=1)  # the object relative to the pad
    local_pad = np.einsum("nij,nki->nkj", pad_mat.reshape(-1, 3, 3), world)  # columns: the pad's axes
    normal_sign = -np.sign(local_pad[:, 0, 1])  # the face in contact: its inward normal is -+ local y
    local_pad[:, :, 0] *= -normal_sign[:, None]  # mirror x so both faces read "as seen from the object"
    return local_pad[:, :, 0::2], np.maximum(local_pad[:, 1, 1] * normal_sign, 0.0)


def group_centres(group: np.ndarray, xy: np.ndarray, fn: np.ndarray) -> np.ndarray:
    """(n, 2) each contact's group's force-weighted centre (its own point when the group has no load).
    Groups are small dense ids: load, x and y moments are summed per group by one bincount, in row
    order."""
    moments = np.concatenate([fn[:, None], fn[:, None] * xy], axis=1)  # (n, 3)
    sums = np.bincount((group[:, None] * 3 + _THREE).ravel(), moments.ravel()).reshape(-1, 3)[group]
    load = sums[:, :1]
    return np.where(load > 1e-12, sums[:, 1:] / np.maximum(load, 1e-12), xy)


def patch_kernels(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 2, 16) weights along the pad's x and y axes of loads spread uniformly from a to b ((n, 2)
    points), blurred by the skin's Gaussian, summing to 1 along each axis (clipped to the pad); a
    patch's grid weights are the outer product of its two rows."""
    along = np.minimum(np.maximum(a[:, :, None] + (b - a)[:, :, None] * _SEGMENT, -_HALF), _HALF)
    d = _CENTRES_SCALED - (along * _SCALE)[..., None]  # (n, 2, 5, 16): taxel - point, in sqrt(2) sigmas
    np.square(d, out=d)
    np.negative(d, out=d)
    w = np.exp(d, out=d).sum(axis=2)
    w /= w.sum(axis=2, keepdims=True)
    return w


def splat(
    pad: np.ndarray, rows: np.ndarray, fn: np.ndarray, kernel: np.ndarray, steps: int, pads: int
) -> np.ndarray:
    """(pads, 5, 16, 16): every touched pad's rows onto its grid in one product, forces averaged over
    the period's physics steps, slip as the load-weighted mean velocity of the contacts under each
    taxel. ``rows`` and ``fn`` are `pad_rows`'s, ``kernel`` `patch_kernels`'."""
    values = np.concatenate([fn[:, None], rows[:, 1], fn[:, None], fn[:, None] * rows[:, 2]], axis=1)
    values[:, :3] /= steps  # (n, 6): normal, shear x, y per physics step; load; load-weighted slip x, y
    touched = np.flatnonzero(np.bincount(pad, minlength=pads))
    mine = pad[:, None] == touched  # (n, touched): each row's own pad
    per_pad = mine[:, :, None] * values[:, None, :]  # (n, touched, 6)
    along_x = (per_pad[..., None] * kernel[:, None, None, 0]).reshape(len(rows), -1)  # (n, touched*6*16)
    grid = (along_x.T @ kernel[:, 1]).reshape(len(touched), 6, -1)  # (touched, 6, 256): x rows, y columns
    load = grid[:, 3:4]
    slip = np.where(load > MIN_FORCE, grid[:, 4:6] / np.maximum(load, MIN_FORCE), 0.0)
    maps = np.zeros((pads, len(TACTILE_CHANNELS), TACTILE_RES * TACTILE_RES))
    maps[touched] = np.concatenate([grid[:, :3], slip], axis=1)
    return maps.reshape(pads, len(TACTILE_CHANNELS), TACTILE_RES, TACTILE_RES)
