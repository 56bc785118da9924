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


def test_the_peg_expert_finds_the_socket_by_touch_alone():
    """After the reset it plans from, the peg expert never reads the hidden offset: each rim contact's
    side, from the pads, narrows where the socket can be. Seeds whose socket sits beyond the clearance
    need the search."""
    env = make_env("insert_peg", render=False)
    expert = make_expert("insert_peg", env)
    searched = 0
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        expert.reset()
        env.unwrapped.privileged = lambda: pytest.fail("the reaction read privileged state")
        done, moves = False, set()
        while not done:
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            done, moves = terminated or truncated, moves | {expert.dy}
        del env.unwrapped.privileged
        assert info["success"], f"seed {seed}: {info['failure']} {info['hidden']}"
        searched += len(moves) > 1
    assert searched >= 3
    env.close()


def test_the_wipe_expert_first_reacts_when_the_polish_sets_and_a_chunk_start_reading_smears():
    """The touch event's time is hidden: the expert holds its press until the set polish drags
    harder, and an expert reading touch only at chunk starts reacts too late for the band."""
    env = make_env("wipe_board", render=False)
    expert = make_expert("wipe_board", env)
    late = make_expert("wipe_board", env, touch_period=50)
    for seed in (3, 4, 5):
        info = run_episode(env, expert, seed)
        onset, first = info["hidden"]["sticky_onset"], expert.reaction_steps[0]
        assert info["success"] and onset < first <= onset + 15, (seed, expert.reaction_steps)
    assert not any(run_episode(env, late, seed)["success"] for seed in (3, 4, 5))
    env.close()
