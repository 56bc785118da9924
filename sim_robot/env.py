"""The gymnasium environment: a `Physics` (readouts) driven by a `Task` (variation, success)."""

from __future__ import annotations

import string
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tacforcing.sim.physics import Physics
from tacforcing.sim.registry import make_task
from tacforcing.sim.spec import ACTION_HIGH, ACTION_LOW, CAMERA_MJCF, CAMERAS, SPEC, sim_spec
from tacforcing.sim.tactile import add_noise
from tacforcing.sim.tasks import Outcome


class TacForcingEnv(gym.Env):
    """Dual-hand tactile manipulation. Actions outside `action_space` are clipped to it; a non-finite
    action raises ValueError. Observations are fresh arrays every step (never views of the simulator)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": SPEC.control_hz}

    def __init__(
        self,
        task: str,
        seed: int | None = None,
        image_size: int = SPEC.image_size,
        render: bool = True,
        tactile: bool = True,
        tactile_noise: bool = True,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.task = make_task(task)
        self.physics = Physics(self.task.scene, tactile=tactile)
        self.spec_sim = sim_spec(image_size)
        self.image_size, self.render_images = image_size, render
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        img = spaces.Box(0, 255, (image_size, image_size, 3), dtype=np.uint8)
        self.observation_space = spaces.Dict(
            {
                "images": spaces.Dict({c: img for c in CAMERAS}),
                "proprio": spaces.Box(-np.inf, np.inf, (SPEC.proprio_dim,), dtype=np.float32),
                "tactile": spaces.Box(-np.inf, np.inf, SPEC.tactile_shape, dtype=np.float32),
                "instruction": spaces.Text(max_length=256, charset=string.printable),
            }
        )
        self._seed, self._step = seed, 0
        self.tactile_noise = tactile_noise and tactile

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed if seed is not None else self._seed)
        self._seed = None  # the constructor's seed applies to the first reset only
        self.physics.restore_nominal()  # the seed alone decides the episode, not the ones before it
        self.task.reset(self.physics, self.np_random)
        self._step = 0
        return self._obs(), self._info(None)

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (SPEC.action_dim,):
            raise ValueError(f"action must have shape ({SPEC.action_dim},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError("action contains NaN or inf")
        self.task.before_step(self.physics, self._step)
        self.physics.control_step(np.clip(action, ACTION_LOW, ACTION_HIGH))
        outcome = self.task.evaluate(self.physics, self._step)
        unstable = self.physics.unstable()
        if unstable is not None:  # never a silent reset: the episode fails with its own reason
            outcome = Outcome(failure="unstable_" + unstable.removeprefix("mjWARN_").lower())
        self._step += 1
        truncated = not outcome.done and self._step >= self.task.max_steps
        return self._obs(), float(outcome.success), outcome.done, truncated, self._info(outcome)

    def _obs(self) -> dict[str, Any]:
        return {
            "images": self._images(),
            "proprio": self.physics.proprio(),
            "tactile": self._touch(),
            "instruction": self.task.instruction,
        }

    def _touch(self) -> np.ndarray:
        maps = self.physics.tactile()
        if self.tactile_noise:  # drawn from the episode's generator: the seed still decides everything
            add_noise(maps, self.np_random)
        return maps

    def _images(self) -> dict[str, np.ndarray]:
        if not self.render_images:  # render=False: black frames of the right shape (fast data paths)
            return {c: np.zeros((self.image_size, self.image_size, 3), np.uint8) for c in CAMERAS}
        return self.camera_frames()

    def camera_frames(self) -> dict[str, np.ndarray]:
        """Render every camera now, whatever ``render`` says: for callers that need frames only
        now and then (a policy looks at the cameras once per chunk, not every control step)."""
        return self.physics.render(CAMERA_MJCF, self.image_size)

    def _info(self, outcome: Any) -> dict[str, Any]:
        return {
            "success": bool(outcome and outcome.success),
            "failure": outcome.failure if outcome else None,
            "hidden": dict(self.task.hidden),
            "step": self._step,
            "warnings": self.physics.warnings(),
        }

    def privileged(self) -> dict[str, Any]:
        """Ground-truth state for scripted experts (never part of the observation)."""
        return self.task.privileged(self.physics)

    def render(self) -> np.ndarray | None:
        """The top camera as uint8 (s, s, 3) with ``render_mode="rgb_array"``; None without a render
        mode (gymnasium's convention: the mode is chosen when the environment is made)."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array'")
            return None
        return self.physics.render({"top": "top"}, self.image_size)["top"]

    def close(self) -> None:
        self.physics.close()  # idempotent: gymnasium allows close() twice
