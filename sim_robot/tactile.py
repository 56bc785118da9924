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

from typing import Any

import mujoco
import numpy as np

from tacforcing.sim.spec import TACTILE_CHANNELS, TACTILE_RES
from tacforcing.sim.tactile_patch import MIN_FORCE, SPREAD, group_centres, pad_rows, patch_kernels, splat

__all__ = ["NOISE_SIGMA", "SPREAD", "PadSensor", "add_noise"]

# Per-taxel sensor noise (1 sigma), in the channels' units: N, N, N, m/s, m/s; zero-mean (a calibrated
# sensor's offset is removed, so an unloaded taxel reads ±noise). Slip noise only where the taxel is
# loaded (elsewhere the sensor has no slip estimate and reads 0).
NOISE_SIGMA = (0.002, 0.001, 0.001, 0.0005, 0.0005)
_SIGMA = np.asarray(NOISE_SIGMA, np.float32)[:, None, None]
_THREE = np.arange(3)


class _Period:
    """One control period's raw copies, in arrays kept from period to period (grown when a period
    holds more): per sample the bodies' velocities and subtree centres and the geoms' poses, per
    contact its geoms and its point, frame and solver force side by side (one gather reads all
    three). Few numpy calls per sample: each costs more than the copy it makes."""

    def __init__(self, nbody: int, ngeom: int, samples: int = 8, contacts: int = 64) -> None:
        self.cvel, self.com = np.empty((samples, nbody, 6)), np.empty((samples, nbody, 3))
        self.xpos, self.xmat = np.empty((samples, ngeom, 3)), np.empty((samples, ngeom, 9))
        self.geom, self.point = np.empty((contacts, 2), np.int64), np.empty((contacts, 15))
        self.counts: list[int] = []  # contacts per sample
        self.contacts = 0

    def add(self, data: mujoco.MjData, contact: Any, geom: np.ndarray) -> None:
        k, r, n = len(self.counts), self.contacts, len(geom)
        if k == len(self.cvel):
            self.cvel, self.com, self.xpos, self.xmat = map(
                _grown, (self.cvel, self.com, self.xpos, self.xmat)
            )
        if r + n > len(self.geom):
            self.geom, self.point = _grown(self.geom, r + n), _grown(self.point, r + n)
        self.cvel[k], self.com[k], self.xpos[k], self.xmat[k] = (
            data.cvel, data.subtree_com, data.geom_xpos, data.geom_xmat)  # fmt: skip
        self.geom[r : r + n] = geom
        point = self.point[r : r + n]
        point[:, :3], point[:, 3:12] = contact.pos[:n], contact.frame[:n]
        point[:, 12:] = data.efc_force[contact.efc_address[:n, None] + _THREE]  # elliptic cone: 3 rows
        self.counts.append(n)
        self.contacts = r + n

    def clear(self) -> None:
        self.counts, self.contacts = [], 0

    def sample_of_contacts(self) -> np.ndarray:
        """(contacts,) the sample each stored contact came from."""
        return np.repeat(np.arange(len(self.counts)), self.counts)


def _grown(a: np.ndarray, at_least: int = 0) -> np.ndarray:
    out = np.empty((max(2 * len(a), at_least), *a.shape[1:]), a.dtype)
    out[: len(a)] = a
    return out


class PadSensor:
    """Accumulates pad contacts over physics steps and reads them as maps (one instance per scene).

    `sample` runs after every third physics step and only copies raw arrays (it is on the simulator's
    hot path: no arithmetic, no allocation); `end_period` reads all contacts of the period in one
    numpy pass, whatever their number (no Python loop over contacts or pads)."""

    def __init__(self, model: mujoco.MjModel, pad_geoms: list[int]) -> None:
        self.model = model
        self.pads = np.asarray(pad_geoms)
        self._is_pad = np.zeros(model.ngeom, dtype=bool)
        self._is_pad[self.pads] = True
        self._pad_index = np.full(model.ngeom, -1)
        self._pad_index[self.pads] = np.arange(len(pad_geoms))
        self._body = np.asarray(model.geom_bodyid)
        self._root = np.asarray(model.body_rootid)
        self.maps = np.zeros((len(pad_geoms), len(TACTILE_CHANNELS), TACTILE_RES, TACTILE_RES), np.float32)
        self._period = _Period(len(self._root), model.ngeom)
        self._steps = 0

    def begin_period(self) -> None:
        self._period.clear()
        self._steps = 0

    def sample(self, data: mujoco.MjData) -> None:
        """Copy this physics step's contacts if any touches a pad, and the bodies' motion."""
        self._steps += 1
        n = data.ncon
        if n == 0:
            return
        contact = data.contact
        geom = contact.geom[:n]
        if np.count_nonzero(self._is_pad[geom]):
            self._period.add(data, contact, geom)

    def end_period(self) -> np.ndarray:
        """Average the period's samples onto the grid; returns the (pads, 5, 16, 16) maps."""
        if not (self._period.contacts and self._steps):
            self.maps[:] = 0.0
            return self.maps
        group, pad, parts = self._pad_contacts()
        rows, fn = pad_rows(*parts)
        kernel = patch_kernels(rows[:, 0], group_centres(group, rows[:, 0], fn))
        self.maps[:] = splat(pad, rows, fn, kernel, self._steps, len(self.pads))
        return self.maps

    def _pad_contacts(self) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """The period's pad contacts in sampling order: their group (the pad against one geom in one
        sample), pad index, and `pad_rows`'s inputs."""
        p = self._period
        geom = p.geom[: p.contacts]
        on_pad = self._is_pad[geom]
        rows = np.flatnonzero(on_pad[:, 0] | on_pad[:, 1])
        sample, g, pad_second = (
            p.sample_of_contacts()[rows],
            geom[rows],
            on_pad[rows, 1],
        )  # both pads: geom2's is read
        pad = np.where(pad_second, g[:, 1], g[:, 0])
        other = np.where(pad_second, g[:, 0], g[:, 1])
        bodies = self._body[np.stack([other, pad], axis=1)]
        index = self._pad_index[pad]
        group = (sample * len(self.pads) + index) * self.model.ngeom + other
        point, at = p.point[rows], sample[:, None]
        parts = [pad_second, point[:, :3], point[:, 3:12], point[:, 12:], p.cvel[at, bodies],
                 p.com[at, self._root[bodies]], p.xpos[sample, pad], p.xmat[sample, pad]]  # fmt: skip
        return group, index, parts


def add_noise(maps: np.ndarray, rng: np.random.Generator) -> None:
    """Add the sensor's per-taxel Gaussian noise (``NOISE_SIGMA``) to (pads, 5, 16, 16) maps in place."""
    loaded = maps[:, 0] > MIN_FORCE
    noise = rng.standard_normal(maps.shape).astype(np.float32)  # float64 draws: the stream stays as it was
    noise *= _SIGMA
    noise[:, 3:] *= loaded[:, None]
    maps += noise
