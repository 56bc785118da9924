"""The fingertip sensor: contact forces and sliding velocities on each pad, spread over a 16×16 grid.

Each fingertip's pad is a 20 mm × 20 mm box face. Every third physics step, the contacts between a
pad and anything else give a point, a force (normal and tangential, from the constraint solver) and
the other body's velocity relative to the pad at that point. MuJoCo resolves a flat contact into the
corners of the overlap (box on box) or the ends of a line (cylinder on box); to turn those points back
into a patch, each contact's force is spread uniformly over the rectangle between it and the
force-weighted centre of its contact group (the pad against one object in one physics step), which
tiles the overlap and keeps the centre of pressure. That is blurred with a Gaussian of width
``SPREAD`` (an elastomer skin), normalised over the grid so a contact at the pad's edge loses nothing:
the pad is covered to its edges and a light pinch at the centre is never a dead zone. Over a control
period the samples are averaged.

Channels (see ``TACTILE_CHANNELS``), pad axes: x along the pad's width (the hand's x axis), y along
the finger (up when the hand is level), both as seen on the pad's contact face:
  0 normal force per taxel (N; the map sums to the pad's total normal force)
  1 shear force along x per taxel (N, signed: the force the object exerts on the pad)
  2 shear force along y per taxel (N, signed; a held object's weight pulls it negative)
  3 slip velocity along x (m/s, signed: the object's velocity relative to the pad, force-weighted)
  4 slip velocity along y (m/s, signed)
"""

from __future__ import annotations

import mujoco
import numpy as np

from tacforcing.sim.spec import TACTILE_CHANNELS, TACTILE_PITCH, TACTILE_RES

SPREAD = 1.5e-3  # m: Gaussian sigma of the skin's point spread (a little over one pitch)
_CENTRES = (np.arange(TACTILE_RES) - (TACTILE_RES - 1) / 2) * TACTILE_PITCH
_HALF = TACTILE_RES * TACTILE_PITCH / 2
_MIN_FORCE = 1e-6  # N: below this a taxel carries no slip estimate
# Per-taxel sensor noise (1 sigma), in the channels' units: N, N, N, m/s, m/s; zero-mean (a calibrated
# sensor's offset is removed, so an unloaded taxel reads ±noise). Slip noise only where the taxel is
# loaded (elsewhere the sensor has no slip estimate and reads 0).
NOISE_SIGMA = (0.002, 0.001, 0.001, 0.0005, 0.0005)
_THREE = np.arange(3)


class PadSensor:
    """Accumulates pad contacts over physics steps and reads them as maps (one instance per scene).

    `sample` runs after every physics step and only copies the few numbers it needs (it is on the
    simulator's hot path); `end_period` does the geometry for the whole period at once."""

    def __init__(self, model: mujoco.MjModel, pad_geoms: list[int]) -> None:
        self.model = model
        self.pads = np.asarray(pad_geoms)
        self._is_pad = np.zeros(model.ngeom, dtype=bool)
        self._is_pad[self.pads] = True
        self._pad_index = np.full(model.ngeom, -1)
        self._pad_index[self.pads] = np.arange(len(pad_geoms))
        self.maps = np.zeros((len(pad_geoms), len(TACTILE_CHANNELS), TACTILE_RES, TACTILE_RES), np.float32)
        self._samples: list[tuple[np.ndarray, ...]] = []
        self._steps = 0

    def begin_period(self) -> None:
        self._samples, self._steps = [], 0

    def sample(self, data: mujoco.MjData) -> None:
        """Copy this physics step's pad contacts: geoms, point, frame, force, the two bodies' motion."""
        self._steps += 1
        n = data.ncon
        if n == 0:
            return
        contact = data.contact
        geom = contact.geom[:n]
        on_pad = self._is_pad[geom]
        rows = np.flatnonzero(on_pad[:, 0] | on_pad[:, 1])
        if rows.size == 0:
            return
        g = geom[rows]
        pad_second = on_pad[rows, 1]  # if both are pads (fingertips touching), read geom2's pad
        pad = np.where(pad_second, g[:, 1], g[:, 0])
        other = np.where(pad_second, g[:, 0], g[:, 1])
        bodies = self.model.geom_bodyid[np.stack([other, pad], axis=1)]
        adr = contact.efc_address[rows]
        group = (len(self._samples) * self.model.ngeom + pad) * self.model.ngeom + other
        self._samples.append(
            (
                group,
                pad,
                pad_second,
                contact.pos[rows],
                contact.frame[rows],
                data.efc_force[adr[:, None] + _THREE],  # elliptic cone: force in the contact frame
                data.cvel[bodies],
                data.subtree_com[self.model.body_rootid[bodies]],
                data.geom_xpos[pad],
                data.geom_xmat[pad],
            )
        )

    def end_period(self) -> np.ndarray:
        """Average the period's samples onto the grid; returns the (pads, 5, 16, 16) maps."""
        self.maps[:] = 0.0
        if self._samples and self._steps:
            parts = [np.concatenate(p) for p in zip(*self._samples, strict=True)]
            s = self._rows(parts[1:])
            centre = _group_centres(parts[0], s[:, 1:3], s[:, 3])
            weight = (
                _patch_kernel(s[:, 1], centre[:, 0])[:, :, None]
                * _patch_kernel(s[:, 2], centre[:, 1])[:, None, :]
            )
            for p in np.unique(s[:, 0]).astype(int):
                sel = s[:, 0] == p
                self.maps[p] = _splat(s[sel], weight[sel], self._steps)
        return self.maps

    def _rows(self, parts: list[np.ndarray]) -> np.ndarray:
        """(n, 8) rows in pad coordinates: pad index, x, y, normal, shear x, shear y, slip x, slip y."""
        pad, pad_second, pos, frame, local, cvel, com, pad_pos, pad_mat = parts
        force = np.einsum("ni,nij->nj", local, frame.reshape(-1, 3, 3))  # on geom2, world frame
        force = np.where(pad_second[:, None], force, -force)  # force on the pad
        vel = cvel[:, :, 3:] + np.cross(cvel[:, :, :3], pos[:, None, :] - com)  # (n, 2, 3) at the point
        rel = vel[:, 0] - vel[:, 1]  # the object relative to the pad
        rot = pad_mat.reshape(-1, 3, 3)  # columns: the pad geom's axes in world
        offset = np.einsum("nij,ni->nj", rot, pos - pad_pos)
        f_pad = np.einsum("nij,ni->nj", rot, force)
        s_pad = np.einsum("nij,ni->nj", rot, rel)
        normal_sign = -np.sign(offset[:, 1])  # the face in contact: its inward normal is -+ local y
        x_sign = -normal_sign  # mirror x so both faces read "as seen from the object"
        fn = np.maximum(f_pad[:, 1] * normal_sign, 0.0)
        return np.stack(
            [
                self._pad_index[pad],
                offset[:, 0] * x_sign,
                offset[:, 2],
                fn,
                f_pad[:, 0] * x_sign,
                f_pad[:, 2],
                s_pad[:, 0] * x_sign,
                s_pad[:, 2],
            ],
            axis=1,
        )


def _group_centres(group: np.ndarray, xy: np.ndarray, fn: np.ndarray) -> np.ndarray:
    """(n, 2) each contact's group's force-weighted centre (its own point when the group has no load)."""
    _, inverse = np.unique(group, return_inverse=True)
    load = np.bincount(inverse, fn)
    centre = np.stack([np.bincount(inverse, fn * xy[:, i]) for i in range(2)], axis=1)
    centre = centre[inverse] / np.maximum(load[inverse], 1e-12)[:, None]
    return np.where((load[inverse] > 1e-12)[:, None], centre, xy)


def _patch_kernel(a: np.ndarray, b: np.ndarray, points: int = 5) -> np.ndarray:
    """(n, 16) weights along one pad axis of a load spread uniformly from a to b, blurred by the skin's
    Gaussian and summing to 1 (clipped to the pad)."""
    along = np.clip(a[:, None] + (b - a)[:, None] * np.linspace(0.0, 1.0, points), -_HALF, _HALF)
    w = np.exp(-0.5 * ((_CENTRES[None, None, :] - along[:, :, None]) / SPREAD) ** 2).sum(axis=1)
    return w / w.sum(axis=1, keepdims=True)


def _splat(s: np.ndarray, weight: np.ndarray, steps: int) -> np.ndarray:
    """One pad's rows onto the grid in one product: forces averaged over the period's physics steps,
    slip as the load-weighted mean velocity of the contacts under each taxel."""
    fn = s[:, 3:4]
    values = np.concatenate([s[:, 3:6] / steps, fn, fn * s[:, 6:8]], axis=1)  # (n, 6)
    grid = values.T @ weight.reshape(len(s), -1)  # (6, 256)
    load = grid[3]
    slip = np.where(load > _MIN_FORCE, grid[4:6] / np.maximum(load, _MIN_FORCE), 0.0)
    return np.concatenate([grid[:3], slip]).reshape(len(TACTILE_CHANNELS), TACTILE_RES, TACTILE_RES)


def add_noise(maps: np.ndarray, rng: np.random.Generator) -> None:
    """Add the sensor's per-taxel Gaussian noise (``NOISE_SIGMA``) to (pads, 5, 16, 16) maps in place."""
    loaded = maps[:, 0] > _MIN_FORCE
    noise = (
        rng.standard_normal(maps.shape).astype(np.float32)
        * np.asarray(NOISE_SIGMA, np.float32)[:, None, None]
    )
    noise[:, 3:] *= loaded[:, None]
    maps += noise
