"""Contract tests run over every task (dm_control suite_test style)."""

import numpy as np
import pytest

from tacforcing.sim import ACTION_HIGH, ACTION_LOW, SPEC, TASKS, make_env, make_expert

SIZE = 32


def _rollout(task: str, seed: int, steps: int = 6) -> list[dict]:
    env = make_env(task, seed=seed, image_size=SIZE)
    expert = make_expert(task, env)
    obs, _ = env.reset()
    expert.reset()
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(expert.act(obs))
        out.append(obs)
    env.close()
    return out


@pytest.mark.parametrize("task", TASKS)
def test_deterministic_under_seed(task):
    a, b = _rollout(task, seed=3), _rollout(task, seed=3)
    for oa, ob in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa["proprio"], ob["proprio"])
        np.testing.assert_array_equal(oa["tactile"], ob["tactile"])
        for cam in SPEC.cameras:
            np.testing.assert_array_equal(oa["images"][cam], ob["images"][cam])


@pytest.mark.parametrize("task", TASKS)
def test_observation_matches_spec_and_space(task):
    env = make_env(task, seed=0, image_size=SIZE)
    obs, info = env.reset()
    assert set(obs["images"]) == set(SPEC.cameras)
    assert all(img.shape == (SIZE, SIZE, 3) and img.dtype == np.uint8 for img in obs["images"].values())
    assert obs["proprio"].shape == (SPEC.proprio_dim,) and obs["proprio"].dtype == np.float32
    assert obs["tactile"].shape == SPEC.tactile_shape and obs["tactile"].dtype == np.float32
    assert isinstance(obs["instruction"], str) and obs["instruction"]
    assert env.action_space.shape == (SPEC.action_dim,)
    assert env.observation_space.contains(obs)
    assert info["hidden"] and info["success"] is False
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_observations_do_not_share_memory(task):
    env = make_env(task, seed=0, image_size=SIZE)
    obs0, _ = env.reset()
    obs1, *_ = env.step(np.zeros(SPEC.action_dim, np.float32))
    for key in ("proprio", "tactile"):
        assert not np.shares_memory(obs0[key], obs1[key])
    for cam in SPEC.cameras:
        assert not np.shares_memory(obs0["images"][cam], obs1["images"][cam])
    before = obs1["proprio"].copy()
    obs1["proprio"][:] = 123.0  # writing into an observation must not touch the simulator
    obs2, *_ = env.step(np.zeros(SPEC.action_dim, np.float32))
    assert not np.any(obs2["proprio"] == 123.0) and np.all(np.isfinite(before))
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_out_of_limit_actions_are_clipped(task):
    env = make_env(task, seed=0, render=False)
    env.reset()
    env.step(ACTION_HIGH + 10.0)
    np.testing.assert_allclose(env.unwrapped.physics.targets(), ACTION_HIGH, rtol=0, atol=1e-6)
    env.step(ACTION_LOW - 10.0)
    np.testing.assert_allclose(env.unwrapped.physics.targets(), ACTION_LOW, rtol=0, atol=1e-6)
    env.close()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_are_refused(bad):
    env = make_env(TASKS[0], seed=0, render=False)
    env.reset()
    action = np.zeros(SPEC.action_dim, np.float32)
    action[3] = bad
    with pytest.raises(ValueError):
        env.step(action)
    with pytest.raises(ValueError):
        env.step(np.zeros(SPEC.action_dim - 1, np.float32))
    env.close()


def test_gymnasium_ids_are_registered():
    import gymnasium

    import tacforcing.sim as sim

    for task, gym_id in sim.GYM_IDS.items():
        assert gym_id in gymnasium.registry
        env = gymnasium.make(gym_id, render=False)
        assert env.unwrapped.task.name == task
        env.close()


def test_camera_frames_on_demand_equal_per_step_rendering():
    eager, lazy = (
        make_env("lift_can", seed=3, image_size=32),
        make_env("lift_can", seed=3, image_size=32, render=False),
    )
    obs_eager, _ = eager.reset(seed=3)
    lazy.reset(seed=3)
    frames = lazy.camera_frames()
    for cam, image in obs_eager["images"].items():
        np.testing.assert_array_equal(frames[cam], image)
    assert frames["top"].max() > 0  # a real picture, not the black placeholder


def test_the_two_hands_differ_only_by_prefix_and_home_pose():
    from tacforcing.sim.physics import ASSETS

    left = (ASSETS / "lh_hand.xml").read_text().splitlines()
    right = (ASSETS / "rh_hand.xml").read_text().splitlines()
    assert len(left) == len(right)
    differ = [(a, b) for a, b in zip(left, right, strict=True) if a.replace("lh_", "rh_") != b]
    assert len(differ) == 2, differ  # the comment naming the hand, and the palm's home x
    assert "Left hand" in differ[0][0] and "Right hand" in differ[0][1]
    assert 'pos="-0.15 0 0.25"' in differ[1][0] and 'pos="0.15 0 0.25"' in differ[1][1]


def test_every_task_registers_its_scene_and_expert():
    from tacforcing.sim.physics import ASSETS
    from tacforcing.sim.registry import expert_class, make_task

    for task in TASKS:
        assert (ASSETS / f"scene_{make_task(task).scene}.xml").exists()
        assert expert_class(task).touch_free_grid()  # a touch-free baseline to search
