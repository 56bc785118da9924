"""Simulator speed figures for `tacforcing bench sim`, quiet and beside a second job.

One environment (and so one offscreen renderer, created once and timed on its own) serves every
figure, as in a long-running process: creating a renderer costs tens of milliseconds and is not part
of stepping. Every timing replays one expert episode `repeats` times and reports the median, in wall
time and in this thread's CPU time: on a shared machine the wall figures carry the other jobs' load,
the CPU ones much less of it. The second job is another process replaying the same episode with touch
and cameras once per chunk, in a loop: what a second sweep worker does to the first.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from tacforcing.sim.spec import CAMERA_MJCF, SPEC

SECOND_JOB = (
    "a second process replaying the same expert episode with touch and 3 cameras once per chunk, in a loop"
)


def _expert_actions(task: str, seed: int = 0) -> list[np.ndarray]:
    """One expert episode's actions, to replay under every timing."""
    from tacforcing.sim.leak_probe import expert_commands

    return expert_commands(task, seed)


def _replay(env: Any, actions: list[np.ndarray], render_every: int = 0, seed: int = 0) -> tuple[float, float]:
    """(wall s, CPU s of this thread) replaying the episode, rendering all cameras every
    ``render_every`` control steps (0: never; 1: demonstration recording; H: once per chunk)."""
    env.reset(seed=seed)
    t0, c0 = time.perf_counter(), time.thread_time()
    for n, a in enumerate(actions):
        if render_every and n % render_every == 0:
            env.unwrapped.camera_frames()
        env.step(a)
    return time.perf_counter() - t0, time.thread_time() - c0


def _median_replay(
    env: Any, actions: list[np.ndarray], repeats: int, render_every: int = 0
) -> tuple[float, float]:
    """Median (wall, CPU) ms per control step over ``repeats`` replays."""
    runs = [_replay(env, actions, render_every) for _ in range(repeats)]
    per_step = 1000 / len(actions)
    return statistics.median(w for w, _ in runs) * per_step, statistics.median(c for _, c in runs) * per_step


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


def _demos_per_minute(task: str, image_size: int, episodes: int = 3) -> float:
    from tacforcing.sim.collect import collect

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        collect([task], episodes, out, image_size=image_size, progress=False)
        return episodes * 60.0 / (time.perf_counter() - t0)


def _step_figures(touch: Any, bare: Any, actions: list[np.ndarray], repeats: int) -> dict[str, float]:
    """Control-step costs: physics only (20 mj_step + our control loop), with the fingertip sensor,
    and the sensor's share, wall and CPU."""
    bare_ms, bare_cpu = _median_replay(bare, actions, repeats)
    touch_ms, touch_cpu = _median_replay(touch, actions, repeats)
    return {
        "control_step_ms_physics_only": round(bare_ms, 3),
        "control_step_ms_with_tactile": round(touch_ms, 3),
        "tactile_ms_per_control_step": round(touch_ms - bare_ms, 3),
        "control_step_cpu_ms_physics_only": round(bare_cpu, 3),
        "control_step_cpu_ms_with_tactile": round(touch_cpu, 3),
        "tactile_cpu_ms_per_control_step": round(touch_cpu - bare_cpu, 3),
        "physics_steps_per_s_tactile_on": round(touch.unwrapped.physics.substeps * 1000 / touch_ms),
        "physics_steps_per_s_tactile_off": round(bare.unwrapped.physics.substeps * 1000 / bare_ms),
    }


def _figures(task: str, image_size: int, actions: list[np.ndarray], repeats: int) -> dict[str, Any]:
    """Every figure once, under whatever else the machine is running now."""
    from tacforcing.sim import make_env

    load_before = os.getloadavg()[0]
    touch = make_env(task, image_size=image_size, render=False)
    bare = make_env(task, render=False, tactile=False)
    out: dict[str, Any] = _step_figures(touch, bare, actions, repeats)
    create_ms, frame_ms = _render(touch, image_size)
    sim_s = len(actions) / SPEC.control_hz
    every_step = _median_replay(touch, actions, repeats, render_every=1)[0]
    per_chunk = _median_replay(touch, actions, repeats, render_every=SPEC.horizon)[0]
    out.update(
        renderer_create_ms=round(create_ms, 1),
        render_ms_per_frame=round(frame_ms, 3),
        real_time_factor=round(sim_s * 1000 / (every_step * len(actions)), 2),
        real_time_factor_render_per_chunk=round(sim_s * 1000 / (per_chunk * len(actions)), 2),
        demos_per_minute=round(_demos_per_minute(task, image_size), 1),
        # other jobs on the cores slow every wall figure: the 1-minute load before and after
        load_average_1min=[round(load_before, 2), round(os.getloadavg()[0], 2)],
    )
    touch.close()
    bare.close()
    return out


@contextlib.contextmanager
def second_job(task: str, image_size: int) -> Iterator[subprocess.Popen]:
    """Run `SECOND_JOB` while the block runs (it has built its scene before the block starts)."""
    cmd = [sys.executable, "-m", "tacforcing.sim.bench", task, str(image_size)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        if proc.stdout is None or proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the second job did not start (exit status {proc.poll()})")
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def run_bench(
    task: str,
    image_size: int = SPEC.image_size,
    repeats: int = 5,
    beside: bool = True,
    job: Callable[[str, int], contextlib.AbstractContextManager] = second_job,
) -> dict[str, Any]:
    """The figures quiet (nothing started by the bench) and, if ``beside``, again beside `job`."""
    actions = _expert_actions(task)
    result: dict[str, Any] = {
        "task": task,
        "image_size": image_size,
        "cameras": len(CAMERA_MJCF),
        "episode_control_steps": len(actions),
        "repeats": repeats,
        "quiet": _figures(task, image_size, actions, repeats),
    }
    if beside:
        with job(task, image_size):
            result["beside_second_job"] = _figures(task, image_size, actions, repeats)
        result["second_job"] = SECOND_JOB
    result.update(mujoco_gl=os.environ.get("MUJOCO_GL", ""), cpu_count=os.cpu_count(), numpy=np.__version__)
    return result


def _second_job_main(task: str, image_size: int) -> None:
    """The second job's process: build the scene, say so, replay until terminated."""
    from tacforcing.sim import make_env

    actions = _expert_actions(task)
    env = make_env(task, image_size=image_size, render=False)
    print("ready", flush=True)
    while True:
        _replay(env, actions, render_every=SPEC.horizon)


if __name__ == "__main__":
    _second_job_main(sys.argv[1], int(sys.argv[2]))
