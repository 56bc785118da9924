"""Simulator speed figures for `tacforcing bench sim`."""

from __future__ import annotations

import os
import tempfile
import time
from typing import Any

import numpy as np

from tacforcing.sim.spec import SPEC


def _physics_rate(task: str, tactile: bool, steps: int = 60) -> float:
    """mj_step calls per second under the expert's actions (control overhead included)."""
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, seed=0, render=False, tactile=tactile)
    expert = make_expert(task, env)
    obs, _ = env.reset()
    expert.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, *_ = env.step(expert.act(obs))
    rate = steps * env.unwrapped.physics.substeps / (time.perf_counter() - t0)
    env.close()
    return rate


def _render_ms(task: str, image_size: int, frames: int = 30) -> float:
    from tacforcing.sim import make_env
    from tacforcing.sim.spec import CAMERA_MJCF

    env = make_env(task, seed=0, image_size=image_size)
    env.reset()
    t0 = time.perf_counter()
    for _ in range(frames):
        env.unwrapped.physics.render(CAMERA_MJCF, image_size)
    ms = (time.perf_counter() - t0) * 1000 / (frames * len(CAMERA_MJCF))
    env.close()
    return ms


def _episode_rtf(task: str, image_size: int, render_every: int = 1) -> tuple[float, int]:
    """Simulated seconds per wall second for one expert episode with tactile and rendering.

    ``render_every`` = 1 renders all cameras every control step (what demonstration recording does);
    = H renders once per action chunk, which is all a chunked policy looks at (``SimRobot``).
    """
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, image_size=image_size, render=render_every == 1)
    expert = make_expert(task, env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    t0, done, n = time.perf_counter(), False, 0
    while not done:
        if render_every > 1 and n % render_every == 0:
            env.unwrapped.camera_frames()
        obs, _, term, trunc, _ = env.step(expert.act(obs))
        done, n = term or trunc, n + 1
    wall = time.perf_counter() - t0
    sim_s = env.unwrapped.physics.time
    env.close()
    return sim_s / wall, n


def _demos_per_minute(task: str, image_size: int, episodes: int = 3) -> float:
    from tacforcing.sim.collect import collect

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        collect([task], episodes, out, image_size=image_size, progress=False)
        return episodes * 60.0 / (time.perf_counter() - t0)


def run_bench(task: str = "lift_can", image_size: int = 64) -> dict[str, Any]:
    on, off = _physics_rate(task, True), _physics_rate(task, False)
    rtf, steps = _episode_rtf(task, image_size)
    return {
        "task": task,
        "image_size": image_size,
        "cameras": 3,
        "physics_steps_per_s_tactile_on": round(on),
        "physics_steps_per_s_tactile_off": round(off),
        "render_ms_per_frame": round(_render_ms(task, image_size), 3),
        "real_time_factor": round(rtf, 2),
        "real_time_factor_render_per_chunk": round(_episode_rtf(task, image_size, SPEC.horizon)[0], 2),
        "episode_control_steps": steps,
        "demos_per_minute": round(_demos_per_minute(task, image_size), 1),
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
        "cpu_count": os.cpu_count(),
        "numpy": np.__version__,
    }
