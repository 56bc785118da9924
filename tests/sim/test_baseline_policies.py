"""No task can be passed without the skill it tests: a uniformly random policy and a policy that sends
zero actions (the hands stay at home) succeed in under 5 % of episodes on every task."""

import numpy as np
import pytest

from tacforcing.sim import ACTION_HIGH, ACTION_LOW, SPEC, TASKS, make_env

EPISODES = 20  # 0 successes of 20 is an upper 95 % bound of 14 %; the fraction asked is < 5 %


def success_rate(task: str, policy) -> float:
    env = make_env(task, render=False)
    rng = np.random.default_rng(0)
    wins = 0
    for seed in range(4000, 4000 + EPISODES):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(policy(rng))
            done = terminated or truncated
        wins += info["success"]
    env.close()
    return wins / EPISODES


@pytest.mark.parametrize("task", TASKS)
def test_a_random_policy_fails(task):
    assert success_rate(task, lambda rng: rng.uniform(ACTION_LOW, ACTION_HIGH)) < 0.05


@pytest.mark.parametrize("task", TASKS)
def test_a_zero_action_policy_fails(task):
    assert success_rate(task, lambda rng: np.zeros(SPEC.action_dim, np.float32)) < 0.05
