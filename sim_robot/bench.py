"""Simulator speed figures for `tacforcing bench sim`.

One environment (and so one offscreen renderer, created once and timed on its own) serves every
figure, as in a long-running process: creating a renderer costs tens of milliseconds and is not part
of stepping.
"""

from __future__ import annotations

import os
import tempfile
import time
from typing import Any

import numpy as np

from tacforcing.sim.spec import CAMERA_MJCF, SPEC


def _expert_actions(task: str, seed: int = 0) -> list[np.ndarray]:
    """One expert episode's actions, to replay under every timing."""
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, render=False)
    expert = make_expert(task, env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    actions, done = [], False
    while not done:
        actions.append(expert.act(obs))
        obs, _, terminated, truncated, _ = env.step(actions[-1])
        done = terminated or truncated
    env.close()
    return actions


def _ms_per_control_step(env: Any, actions: list[np.ndarray], seed: int = 0) -> float:
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return (time.perf_counter() - t0) * 1000 / len(actions)


def _render(env: Any, image_size: int, frames: int = 30) -> tuple[float, float]:
    """(ms to create the renderer, ms per camera frame after that)."""
    physics = env.unwrapped.physics
    t0 = time.perf_counter()
    physics.render(CAMERA_MJCF, image_size)
    create = (time.perf_counter() - t0) * 1000
    t0 = time.perf_counter()
    for _ in range(frames):
        physics.render(CAMERA_MJCF, image_size)
    return create, (time.perf_counter() - t0) * 1000 / (frames * len(CAMERA_MJCF))


def _episode_rtf(env: Any, actions: list[np.ndarray], render_every: int, seed: int = 0) -> float:
    """Simulated seconds per wall second replaying an episode, rendering all cameras every
    ``render_every`` control steps (1: demonstration recording; H: once per chunk, as a policy looks)."""
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for n, a in enumerate(actions):
        if n % render_every == 0:
            env.unwrapped.camera_frames()
        env.step(a)
    return len(actions) / SPEC.control_hz / (time.perf_counter() - t0)


def _demos_per_minute(task: str, image_size: int, episodes: int = 3) -> float:
    from tacforcing.sim.collect import collect

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        collect([task], episodes, out, image_size=image_size, progress=False)
        return episodes * 60.0 / (time.perf_counter() - t0)


def run_bench(task: str, image_size: int = SPEC.image_size) -> dict[str, Any]:
    from tacforcing.sim import make_env

    actions = _expert_actions(task)
    touch, bare = (
        make_env(task, image_size=image_size, render=False),
        make_env(task, render=False, tactile=False),
    )
    bare_ms, touch_ms = _ms_per_control_step(bare, actions), _ms_per_control_step(touch, actions)
    create_ms, frame_ms = _render(touch, image_size)
    result = {
        "task": task,
        "image_size": image_size,
        "cameras": len(CAMERA_MJCF),
        "control_step_ms_physics_only": round(bare_ms, 3),
        "control_step_ms_with_tactile": round(touch_ms, 3),
        "tactile_ms_per_control_step": round(touch_ms - bare_ms, 3),
        "physics_steps_per_s_tactile_on": round(touch.unwrapped.physics.substeps * 1000 / touch_ms),
        "physics_steps_per_s_tactile_off": round(bare.unwrapped.physics.substeps * 1000 / bare_ms),
        "renderer_create_ms": round(create_ms, 1),
        "render_ms_per_frame": round(frame_ms, 3),
        "real_time_factor": round(_episode_rtf(touch, actions, 1), 2),
        "real_time_factor_render_per_chunk": round(_episode_rtf(touch, actions, SPEC.horizon), 2),
        "episode_control_steps": len(actions),
        "demos_per_minute": round(_demos_per_minute(task, image_size), 1),
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
        "load_average_1min": round(os.getloadavg()[0], 2),  # other jobs on the cores slow every figure
        "cpu_count": os.cpu_count(),
        "numpy": np.__version__,
    }
    touch.close()
    bare.close()
    return result
