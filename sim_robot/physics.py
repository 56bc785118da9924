"""Physics readouts and actuation for the dual-hand scenes (no task logic here).

`Physics` owns one MjModel/MjData pair: it steps the 600 Hz physics under 30 Hz position targets that are
interpolated inside each control period, accumulates the fingertip tactile maps over that period and
reads proprioception, contacts and camera images. Hidden physical parameters are written through
`set_mass` / `set_com` / `set_friction` / `set_pose`, always from the XML's nominal values (an episode
never inherits the previous one's), and `reset` recomputes what MuJoCo derives from them.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # must precede `import mujoco`; osmesa also works (slower).

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from tacforcing.sim.spec import CONTROL_HZ, FINGERTIPS, HAND_ACTION_NAMES, HANDS, WRIST_NAMES  # noqa: E402
from tacforcing.sim.tactile import PadSensor  # noqa: E402

ASSETS = Path(__file__).resolve().parent / "assets"
_JOINTS = tuple(f"{h}_{n}" for h in HANDS for n in HAND_ACTION_NAMES)
# Model fields a task may change per episode; restored from the XML's values at every reset.
_HIDDEN_FIELDS = (
    "body_mass",
    "body_inertia",
    "body_ipos",
    "body_sameframe",
    "body_pos",
    "body_quat",
    "geom_friction",
)
TACTILE_STRIDE = 3  # physics steps between tactile samples
# Warnings that mean the physics is no longer trustworthy (MuJoCo may even have reset the state).
UNSTABLE_WARNINGS = (
    "mjWARN_INERTIA",
    "mjWARN_CONTACTFULL",
    "mjWARN_CNSTRFULL",
    "mjWARN_BADQPOS",
    "mjWARN_BADQVEL",
    "mjWARN_BADQACC",
    "mjWARN_BADCTRL",
)


class Physics:
    """One scene's model and data, with the control step and every readout the tasks need."""

    def __init__(self, scene: str, tactile: bool = True) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(ASSETS / f"scene_{scene}.xml"))
        self.data = mujoco.MjData(self.model)
        self.substeps = round(1.0 / (CONTROL_HZ * self.model.opt.timestep))
        self.tactile_enabled = tactile
        self._qadr = np.array([self.model.joint(j).qposadr[0] for j in _JOINTS])
        self._vadr = np.array([self.model.joint(j).dofadr[0] for j in _JOINTS])
        self._act = np.array([self.model.actuator(j).id for j in _JOINTS])
        # Proprioception's wrist channels read the flange: the arm's encoders sit before the
        # compliant wrist mount (the position servo's spring), so they track the command and never
        # see the mount deflect under a load. Measured joints there would tell the can's fill by its
        # sag (1.6-6.5 mm) to a policy without touch. The fingers' encoders read the fingers.
        self._wrist = np.array([n in WRIST_NAMES for _ in HANDS for n in HAND_ACTION_NAMES])
        self._flange_vel = np.zeros(len(_JOINTS))
        self.sensor = PadSensor(self.model, [self.model.geom(f"{f}_pad").id for f in FINGERTIPS])
        self._tactile = self.sensor.maps.copy()
        self._nominal = {f: getattr(self.model, f).copy() for f in _HIDDEN_FIELDS}
        self._renderer: mujoco.Renderer | None = None

    # ---- state -------------------------------------------------------------------------------
    def restore_nominal(self) -> None:
        """Every hidden parameter back to the XML's value (called before a task samples new ones)."""
        for f, value in self._nominal.items():
            getattr(self.model, f)[:] = value

    def set_mass(self, body: str, mass: float) -> None:
        """Mass and inertia (same shape, new density) from the nominal values, never the current ones."""
        bid = self.model.body(body).id
        self.model.body_mass[bid] = mass
        self.model.body_inertia[bid] = (
            self._nominal["body_inertia"][bid] * mass / self._nominal["body_mass"][bid]
        )

    def set_com(self, body: str, offset: np.ndarray) -> None:
        """Move the centre of mass in the body frame (the body's frame no longer coincides with it)."""
        bid = self.model.body(body).id
        self.model.body_ipos[bid] = self._nominal["body_ipos"][bid] + np.asarray(offset)
        self.model.body_sameframe[bid] = 0  # else MuJoCo ignores body_ipos

    def set_friction(self, geom: str, sliding: float) -> None:
        self.model.geom_friction[self.model.geom(geom).id, 0] = sliding

    def set_pose(self, body: str, pos: np.ndarray, quat: np.ndarray | None = None) -> None:
        bid = self.model.body(body).id
        self.model.body_pos[bid] = pos
        if quat is not None:
            self.model.body_quat[bid] = quat

    def set_external_force(self, body: str, force: np.ndarray, point: np.ndarray | None = None) -> None:
        """A world-frame force (N) on `body`, at its centre of mass or at world `point`; held until
        changed (`reset` clears it). Loads that change during an episode (a can being filled)."""
        bid = self.model.body(body).id
        wrench = np.zeros(6)
        wrench[:3] = force
        if point is not None:  # MuJoCo applies xfrc at the centre of mass: add the lever's torque
            wrench[3:] = np.cross(np.asarray(point) - self.data.xipos[bid], force)
        self.data.xfrc_applied[bid] = wrench

    def reset(self) -> None:
        """Start state; recomputes the constants MuJoCo derives from the (possibly changed) model."""
        mujoco.mj_setConst(
            self.model, self.data
        )  # mass matrix, invweights: else gravity and inertia disagree
        mujoco.mj_resetData(self.model, self.data)
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._tactile[:] = 0.0
        self._flange_vel[:] = 0.0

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
        self._flange_vel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # ---- control -----------------------------------------------------------------------------
    def control_step(self, target: np.ndarray) -> None:
        """Advance one control period towards `target` (ramped linearly: held steps cause slip spikes)."""
        start = self.data.ctrl[self._act].copy()
        self._flange_vel[:] = (target - start) * CONTROL_HZ  # the target's ramp over this period
        self.sensor.begin_period()
        for k in range(1, self.substeps + 1):
            self.data.ctrl[self._act] = start + (target - start) * (k / self.substeps)
            mujoco.mj_step(self.model, self.data)
            # Every third physics step, the last included (200 Hz): a last-step-only read misses slip
            # events, every step costs 3x more, and an odd stride does not alias the 300 Hz chatter.
            if self.tactile_enabled and (self.substeps - k) % TACTILE_STRIDE == 0:
                self.sensor.sample(self.data)
        if self.tactile_enabled:
            self._tactile[:] = self.sensor.end_period()

    # ---- readouts ----------------------------------------------------------------------------
    def tactile(self) -> np.ndarray:
        """(4, 5, 16, 16) float32, period-averaged: normal, shear x, shear y (N), slip x, y (m/s)."""
        return self._tactile.copy()

    def proprio(self) -> np.ndarray:
        q = np.where(self._wrist, self.data.ctrl[self._act], self.data.qpos[self._qadr]).reshape(2, -1)
        v = np.where(self._wrist, self._flange_vel, self.data.qvel[self._vadr]).reshape(2, -1)
        return np.concatenate([q[0], v[0], q[1], v[1]]).astype(np.float32)

    def body_pos(self, name: str) -> np.ndarray:
        return self.data.xpos[self.model.body(name).id].copy()

    def body_mat(self, name: str) -> np.ndarray:
        return self.data.xmat[self.model.body(name).id].reshape(3, 3).copy()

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

    def unstable(self) -> str | None:
        """The first physics warning raised so far that invalidates the episode, or None."""
        raised = self.warnings()
        return next((w for w in UNSTABLE_WARNINGS if w in raised), None)

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (instability, contact buffer, bad qacc ...), by name."""
        counts = self.data.warning.number  # one vectorised read: this runs after every control step
        if not counts.any():
            return {}
        return {mujoco.mjtWarning(int(i)).name: int(counts[i]) for i in np.flatnonzero(counts)}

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
