"""gymnasium conventions: the full env checker (render included), render modes, episode limits, ids."""

from __future__ import annotations

import subprocess
import sys
import warnings
from importlib.metadata import entry_points

import numpy as np
import pytest

import tacforcing.sim as sim
from tacforcing.sim.registry import GYM_MODULE, task_classes

SIZE = 16
# check_env's advice on our spaces (unbounded proprio/touch, robot-unit action limits), not failures.
ADVICE = ("we recommend using a symmetric", "This is probably too")


@pytest.mark.parametrize("task", sim.TASKS)
def test_check_env_passes_in_full(task):
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(sim.GYM_IDS[task], render_mode="rgb_array", image_size=SIZE)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)  # not skip_render_check: every declared render mode is made and rendered
    env.close()
    problems = [str(w.message) for w in caught if not any(a in str(w.message) for a in ADVICE)]
    assert not problems, problems


@pytest.mark.parametrize("task", sim.TASKS)
def test_registered_with_the_task_episode_limit(task):
    import gymnasium

    spec = gymnasium.spec(sim.GYM_IDS[task])
    assert spec.max_episode_steps == task_classes()[task].max_steps


def test_render_mode_rgb_array_returns_the_top_camera():
    import gymnasium

    env = gymnasium.make("tacforcing/LiftCan-v0", render_mode="rgb_array", image_size=SIZE)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (SIZE, SIZE, 3) and frame.dtype == np.uint8 and frame.max() > 0
    env.close()
    with pytest.raises(ValueError, match="render_mode"):
        sim.make_env("lift_can", render_mode="human")


def test_no_render_mode_renders_nothing():
    env = sim.make_env("lift_can", image_size=SIZE, render=False)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert env.render() is None
    env.close()


def test_gymnasium_plugin_entry_point_registers_the_ids():
    (ep,) = [e for e in entry_points(group="gymnasium.envs") if e.name == "tacforcing"]
    ep.load()()  # what gymnasium 0.26-0.29 run on import
    import gymnasium

    assert set(sim.GYM_IDS.values()) <= set(gymnasium.registry)


def test_module_prefixed_id_needs_no_import_of_ours():
    code = (
        "import gymnasium as g, sys; "
        f"e = g.make('{GYM_MODULE}:tacforcing/LiftCan-v0', image_size={SIZE}); "
        "print(type(e.unwrapped).__name__, e.spec.max_episode_steps)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["TacForcingEnv", str(task_classes()["lift_can"].max_steps)]


def test_every_id_is_made_after_import_tacforcing_sim_in_a_fresh_process():
    """What the README says (gymnasium >= 1.0 loads no plugins on its own import): one import of
    ours, then the plain ids; without it, gymnasium cannot know them."""
    ids = sorted(sim.GYM_IDS.values())
    code = (
        "import gymnasium, tacforcing.sim; "
        f"envs = [gymnasium.make(i, image_size={SIZE}) for i in {ids!r}]; "
        "print(len(envs), gymnasium.__version__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    count, version = out.stdout.split()
    assert int(count) == len(ids)
    if int(version.split(".")[0]) >= 1:  # no plugin loader: the plain id alone is unknown
        bare = "import gymnasium; gymnasium.make('tacforcing/LiftCan-v0')"
        alone = subprocess.run([sys.executable, "-c", bare], capture_output=True, text=True, timeout=120)
        assert alone.returncode != 0 and "Namespace tacforcing not found" in alone.stderr
