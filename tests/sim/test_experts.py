"""Every task's scripted expert succeeds on a few fixed seeds, and its scene steps without warnings."""

import pytest

from tacforcing.sim import TASKS, make_env, make_expert

SEEDS = (0, 1, 2)


def run_episode(env, expert, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    expert.reset()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        done = terminated or truncated
    return info


@pytest.mark.parametrize("task", TASKS)
def test_expert_succeeds_without_warnings(task):
    env = make_env(task, render=False)
    expert = make_expert(task, env)
    for seed in SEEDS:
        info = run_episode(env, expert, seed)
        assert info["success"], f"{task} seed {seed}: {info['failure']} {info['hidden']}"
        assert info["warnings"] == {}, f"{task} seed {seed}: MuJoCo warnings {info['warnings']}"
    env.close()
