"""The leak probe finds information where it is and none where it is not, and its expert replay runs
an expert's commands of another seed, open loop."""

import json
import subprocess
import sys

import numpy as np

from tacforcing.sim.leak_probe import Replay, actors, probe
from tacforcing.sim.spec import SPEC


def synthetic(rng, n_episodes: int, informative: bool) -> dict[str, np.ndarray]:
    rows = 10 * n_episodes
    target = rng.uniform(0, 2, (rows, 1))
    noise = rng.normal(size=(rows, 40))
    free = noise.copy()
    if informative:
        free[:, 3] = target[:, 0] + 0.01 * rng.normal(size=rows)  # one pixel-like feature carries it
    return {
        "free": free,
        "touch": np.concatenate([target + 0.01 * rng.normal(size=(rows, 1)), noise[:, :5]], axis=1),
        "target": target,
        "episode": np.repeat(np.arange(n_episodes), 10).astype(float),
        "names": np.array(["added_mass"]),
    }


def test_a_feature_that_carries_the_state_is_found_and_noise_is_not():
    rng = np.random.default_rng(0)
    leaky = probe(synthetic(rng, 60, True), synthetic(rng, 20, True), "free")["added_mass"]
    clean = probe(synthetic(rng, 60, False), synthetic(rng, 20, False), "free")["added_mass"]
    assert max(leaky.values()) > 0.95
    assert max(clean.values()) < 0.2


def test_replay_plays_the_commands_in_order_then_holds_the_last():
    commands = [np.full(SPEC.action_dim, float(i)) for i in range(3)]
    replay = Replay(commands)
    played = [replay.act({})[0] for _ in range(5)]
    assert played == [0.0, 1.0, 2.0, 2.0, 2.0]
    replay.reset()
    assert replay.act({})[0] == 0.0


def test_each_replayed_episode_gets_the_expert_commands_of_the_next_seed():
    from tacforcing.sim import make_env
    from tacforcing.sim.leak_probe import expert_commands

    seeds = range(40, 42)
    env = make_env("lift_can", render=False)
    replays = actors("lift_can", env, seeds, "expert-replay")
    env.close()
    for replay, partner in zip(replays, (41, 40), strict=True):
        expected = expert_commands("lift_can", partner)
        assert len(replay.commands) == len(expected)
        np.testing.assert_array_equal(np.stack(replay.commands), np.stack(expected))


def test_the_command_writes_a_record_per_task(tmp_path):
    out = tmp_path / "leak.json"
    cmd = [sys.executable, "-m", "tacforcing.sim.leak_probe", "--task", "lift_can", "--train-episodes", "3"]
    cmd += ["--test-episodes", "2", "--rollout", "expert-replay", "--json", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    (record,) = json.loads(out.read_text())
    assert (
        record["task"] == "lift_can" and record["rollout"] == "expert-replay" and record["image_size"] == 32
    )
    assert set(record["r2_best"]) == {"added_mass"} and record["boundaries_test"] > 0
    assert isinstance(record["leaks"], bool) and isinstance(record["touch_carries"], bool)


def test_every_task_probes_the_same_targets_at_the_start_and_after_its_end():
    from tacforcing.sim import TASKS, make_env

    for task in TASKS:
        env = make_env(task, render=False, tactile=False)
        env.reset(seed=1)
        before = set(env.unwrapped.task.probe_targets(0))
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(np.zeros(SPEC.action_dim, np.float32))
            done = terminated or truncated
        assert set(env.unwrapped.task.probe_targets(0)) == before and before, task
        env.close()


def test_the_state_is_revealed_from_the_fill_onset_and_while_the_peg_presses_on_the_rim():
    from tacforcing.sim import make_env, make_expert

    env = make_env("lift_can", render=False, tactile=False)
    env.reset(seed=5)
    onset = env.unwrapped.task.fill.onset
    assert not env.unwrapped.task.revealed(onset - 1) and env.unwrapped.task.revealed(onset)
    env.close()
    env = make_env("insert_peg", render=False)
    expert, revealed = make_expert("insert_peg", env, reactive=False), []
    obs, _ = env.reset(seed=5)
    expert.reset()
    for step in range(200):
        obs, _, terminated, truncated, _ = env.step(expert.act(obs))
        revealed.append(env.unwrapped.task.revealed(step))
        if terminated or truncated:
            break
    first = revealed.index(True)  # the touch-free plan meets the rim at the hidden height
    assert first > 20 and not any(revealed[:first])
    env.close()
