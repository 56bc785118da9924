"""Physics readouts and actuation for the dual-hand scenes (no task logic here).

`Physics` owns one MjModel/MjData pair: it steps the 600 Hz physics under 30 Hz position targets that are
interpolated inside each control period, accumulates the fingertip tactile maps over that period and
reads proprioception, contacts and camera images.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # must precede `import mujoco`; osmesa also works (slower).

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from tacforcing.sim.spec import (  # noqa: E402
    CONTROL_HZ,
    FINGERTIPS,
    HAND_ACTION_NAMES,
    HANDS,
    TACTILE_RES,
)

ASSETS = Path(__file__).resolve().parent / "assets"
_JOINTS = tuple(f"{h}_{n}" for h in HANDS for n in HAND_ACTION_NAMES)


class Physics:
    """One scene's model and data, with the control step and every readout the tasks need."""

    def __init__(self, scene: str, tactile: bool = True) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(ASSETS / f"scene_{scene}.xml"))
        self.data = mujoco.MjData(self.model)
        self.substeps = round(1.0 / (CONTROL_HZ * self.model.opt.timestep))
        self.tactile_enabled = tactile
        if not tactile:
            self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
        self._qadr = np.array([self.model.joint(j).qposadr[0] for j in _JOINTS])
        self._vadr = np.array([self.model.joint(j).dofadr[0] for j in _JOINTS])
        self._act = np.array([self.model.actuator(j).id for j in _JOINTS])
        self._sadr = [self.model.sensor(f"{f}_tactile").adr[0] for f in FINGERTIPS]
        self._tactile = np.zeros((len(FINGERTIPS), 3, TACTILE_RES, TACTILE_RES), dtype=np.float32)
        self._renderer: mujoco.Renderer | None = None

    # ---- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._tactile[:] = 0.0

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def targets(self) -> np.ndarray:
        return self.data.ctrl[self._act].copy()

    def set_hand_qpos(self, q: np.ndarray) -> None:
        """Teleport both hands' joints (used by resets that start with an object in hand)."""
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._vadr] = 0.0
        self.data.ctrl[self._act] = q
        mujoco.mj_forward(self.model, self.data)

    # ---- control -----------------------------------------------------------------------------
    def control_step(self, target: np.ndarray) -> None:
        """Advance one control period towards `target` (ramped linearly: held steps cause slip spikes)."""
        start = self.data.ctrl[self._act].copy()
        acc = np.zeros_like(self.data.sensordata)
        for k in range(1, self.substeps + 1):
            self.data.ctrl[self._act] = start + (target - start) * (k / self.substeps)
            mujoco.mj_step(self.model, self.data)
            if self.tactile_enabled:
                acc += self.data.sensordata
        if self.tactile_enabled:
            # Slip and normal velocity: mean over the period (a last-sample read misses slip events);
            # depth: the final sample (the state the next action starts from).
            mean = self._split(acc / self.substeps)
            mean[:, 0] = self._split(self.data.sensordata)[:, 0]
            self._tactile[:] = mean

    def _split(self, sensordata: np.ndarray) -> np.ndarray:
        n = TACTILE_RES * TACTILE_RES
        maps = [sensordata[a : a + 3 * n].reshape(3, TACTILE_RES, TACTILE_RES) for a in self._sadr]
        return np.stack(maps)

    # ---- readouts ----------------------------------------------------------------------------
    def tactile(self) -> np.ndarray:
        """(4, 3, 16, 16) float32: depth (m), |slip| (m/s), |normal velocity| (m/s), period-averaged."""
        return self._tactile.copy()

    def proprio(self) -> np.ndarray:
        q = self.data.qpos[self._qadr].reshape(2, -1)
        v = self.data.qvel[self._vadr].reshape(2, -1)
        return np.concatenate([q[0], v[0], q[1], v[1]]).astype(np.float32)

    def body_pos(self, name: str) -> np.ndarray:
        return self.data.xpos[self.model.body(name).id].copy()

    def body_mat(self, name: str) -> np.ndarray:
        return self.data.xmat[self.model.body(name).id].reshape(3, 3).copy()

    def site_pos(self, name: str) -> np.ndarray:
        return self.data.site_xpos[self.model.site(name).id].copy()

    def contact_force(self, geoms_a: set[int], geoms_b: set[int]) -> float:
        """Total normal force (N) over the contacts between two sets of geom ids."""
        total, f6 = 0.0, np.zeros(6)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if (c.geom1 in geoms_a and c.geom2 in geoms_b) or (c.geom2 in geoms_a and c.geom1 in geoms_b):
                mujoco.mj_contactForce(self.model, self.data, i, f6)
                total += abs(f6[0])
        return total

    def geom_ids(self, *names: str) -> set[int]:
        return {self.model.geom(n).id for n in names}

    def body_geom_ids(self, body: str) -> set[int]:
        bid = self.model.body(body).id
        return {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == bid}

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (instability, contact buffer, bad qacc ...), by name."""
        return {
            mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(self.data.warning) if w.number > 0
        }

    # ---- rendering ---------------------------------------------------------------------------
    def render(self, cameras: dict[str, str], size: int) -> dict[str, np.ndarray]:
        """One uint8 (size, size, 3) image per camera, shadows and reflections off (10x cheaper on CPU)."""
        if self._renderer is None or self._renderer.height != size:
            self.close()
            self._renderer = mujoco.Renderer(self.model, height=size, width=size)
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        out = {}
        for key, cam in cameras.items():
            self._renderer.update_scene(self.data, camera=cam)
            out[key] = self._renderer.render().copy()
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
