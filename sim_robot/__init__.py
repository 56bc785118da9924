"""TacForcing's MuJoCo dual-hand simulator: scenes, fingertip touch, tasks, scripted experts, recording.

Importing this package is light (no MuJoCo): it registers the gymnasium ids `tacforcing/<Task>-v0`.
MuJoCo is imported when an environment is made.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from tacforcing.sim.registry import GYM_IDS, TASKS, register_gym_ids
from tacforcing.sim.spec import ACTION_HIGH, ACTION_LOW, SPEC, SimSpec, sim_spec

if TYPE_CHECKING:
    from tacforcing.sim.env import TacForcingEnv

__all__ = [
    "ACTION_HIGH",
    "ACTION_LOW",
    "GYM_IDS",
    "SPEC",
    "TASKS",
    "SimSpec",
    "make_env",
    "make_expert",
    "sim_spec",
]


def make_env(
    task: str,
    seed: int | None = None,
    image_size: int = SPEC.image_size,
    render: bool = True,
    tactile: bool = True,
    render_mode: str | None = None,
) -> TacForcingEnv:
    """A gymnasium environment for `task` (snake_case, one of TASKS); `seed` seeds the first reset;
    ``render_mode="rgb_array"`` makes ``env.render()`` return the top camera."""
    from tacforcing.sim.env import TacForcingEnv

    return TacForcingEnv(
        task, seed=seed, image_size=image_size, render=render, tactile=tactile, render_mode=render_mode
    )


def make_expert(
    task: str,
    env: Any,
    reactive: bool = True,
    plan: dict[str, float] | None = None,
    touch_period: int | None = SPEC.block,
) -> Any:
    """The scripted expert for `task` on `env` (privileged state); `reactive=False` never reacts to
    touch and follows the constant plan `plan` (defaults: the expert's `default_plan`). The reactive
    expert reads touch every `touch_period` control steps (default: every block; None: never)."""
    from tacforcing.sim.experts import make_expert as _make

    return _make(task, env, reactive=reactive, plan=plan, touch_period=touch_period)


register_gym_ids()
