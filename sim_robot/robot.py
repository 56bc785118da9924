"""The MuJoCo simulator as a :class:`~tacforcing.client.robots.base.Robot`: the simulated robot lives
with the simulator, which may use the client's small types; the client never imports the simulator.

MuJoCo is imported when a :class:`SimRobot` is made, never when this module is imported.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tacforcing.client.robots.base import Observation, RobotSpec, RobotStatus
from tacforcing.sim.spec import SPEC, sim_spec

# Of each action dimension's range per control tick. The scripted experts move a finger target by up to
# 0.285 of its range in one tick (open → pre-shape at the first step, measured on data/demos32), so the
# bound sits well above that and still refuses a policy that jumps across half the workspace.
MAX_STEP_FRACTION = 0.5


def sim_robot_spec(image_size: int, max_step_fraction: float = MAX_STEP_FRACTION) -> RobotSpec:
    s = sim_spec(image_size)
    low, high = np.asarray(s.action_low, np.float32), np.asarray(s.action_high, np.float32)
    return RobotSpec(
        cameras={cam: (image_size, image_size, 3) for cam in s.cameras},
        proprio_shape=(s.proprio_dim,),
        tactile_shape=tuple(s.tactile_shape),
        action_dim=s.action_dim,
        control_hz=float(s.control_hz),
        action_low=low,
        action_high=high,
        max_step=(high - low) * max_step_fraction,
        action_names=tuple(s.action_names),
    )


class SimRobot:
    """One simulated episode at a time: :meth:`reset` starts one; ``apply``/``hold`` step the physics."""

    def __init__(
        self,
        task: str,
        image_size: int | None = None,
        render: bool = True,
        max_step_fraction: float = MAX_STEP_FRACTION,
    ) -> None:
        from tacforcing.sim import make_env

        image_size = SPEC.image_size if image_size is None else image_size  # None: the simulator's
        self.task = task
        # Frames are rendered only when observe() asks (once per chunk), not on every physics tick:
        # rendering three cameras costs more than the physics itself.
        self.render = render
        self.env = make_env(task, image_size=image_size, render=False)
        self.spec = sim_robot_spec(image_size, max_step_fraction)
        self._obs: dict[str, Any] | None = None
        self._status = RobotStatus()
        self._target: np.ndarray | None = None
        self.info: dict[str, Any] = {}

    def reset(self, seed: int | None = None) -> None:
        self._obs, self.info = self.env.reset(seed=seed)
        self._status, self._target = RobotStatus(), None

    def _current(self) -> dict[str, Any]:
        if self._obs is None:
            raise RuntimeError("call reset() before using the robot")
        return self._obs

    def observe(self) -> Observation:
        obs = self._current()
        images = self.env.unwrapped.camera_frames() if self.render else obs["images"]
        return Observation(images, obs["proprio"], obs["instruction"])

    def read_tactile(self) -> np.ndarray:
        return self._current()["tactile"]

    def measured_position(self) -> np.ndarray:
        """Joint positions in the action layout, picked out of proprio by the simulator's spec."""
        pos = self._current()["proprio"][list(SPEC.position_in_proprio)].astype(np.float32)
        return np.clip(pos, self.spec.action_low, self.spec.action_high)

    def last_target(self) -> np.ndarray:
        return self.measured_position() if self._target is None else self._target.copy()

    def apply(self, action: np.ndarray) -> None:
        action = np.asarray(action, np.float32)
        self._obs, _, terminated, truncated, self.info = self.env.step(action)
        self._target = action.copy()
        if terminated or truncated:
            self._status = RobotStatus(True, bool(self.info.get("success")), self.info.get("failure"))

    def hold(self) -> None:
        # Position servos: re-commanding the last target keeps the hand where it was sent.
        self.apply(self.last_target())

    def status(self) -> RobotStatus:
        return self._status

    def close(self) -> None:
        self.env.close()
