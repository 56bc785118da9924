"""Hidden physics acts as a real object's would, is set from the seed alone, and a broken simulation
ends the episode (contract over every task, through the public environment API)."""

import numpy as np
import pytest

from tacforcing.sim import TASKS, make_env, make_expert
from tacforcing.sim.tasks.lift_bar import load_share
from tacforcing.sim.touch import PADS_OF_HAND, pad_summary

FREE_BODY = {"lift_can": "can", "lift_bar": "bar", "insert_peg": "peg"}
SEEDS = (11, 12, 13, 14)


def _free_fall(env, body: str) -> float:
    """Vertical acceleration (m/s²) of `body` released at rest 1 m above everything."""
    physics = env.unwrapped.physics
    jnt = physics.model.body(body).jntadr[0]
    qadr, vadr = physics.model.jnt_qposadr[jnt], physics.model.jnt_dofadr[jnt]
    physics.data.qpos[qadr : qadr + 3] = [0.6, 0.6, 1.5]
    physics.data.qvel[vadr : vadr + 6] = 0.0
    physics.forward()
    steps = 10
    import mujoco

    for _ in range(steps):
        mujoco.mj_step(physics.model, physics.data)
    return float(physics.data.qvel[vadr + 2] / (steps * physics.model.opt.timestep))


@pytest.mark.parametrize("task", sorted(FREE_BODY))
def test_free_fall_is_g_for_every_sampled_mass(task):
    env = make_env(task, render=False)
    masses = set()
    for seed in SEEDS:
        _, info = env.reset(seed=seed)
        masses.add(round(float(env.unwrapped.physics.model.body(FREE_BODY[task]).mass[0]), 6))
        assert _free_fall(env, FREE_BODY[task]) == pytest.approx(-9.81, rel=0.01)
    env.close()
    assert task == "insert_peg" or len(masses) == len(SEEDS)  # the mass really varies


def _hold(env, expert, seed: int) -> tuple[dict, np.ndarray]:
    obs, info = env.reset(seed=seed)
    expert.reset()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        done = terminated or truncated
    return info, obs["tactile"]


def test_lift_bar_load_share_follows_the_hidden_centre_of_mass():
    env = make_env("lift_bar", render=False)
    expert = make_expert("lift_bar", env)
    shares = []
    for seed in range(20, 28):
        info, touch = _hold(env, expert, seed)
        if not info["success"]:  # the expert fails ~2 %: too few successes fails the test below
            continue
        s = pad_summary(touch)
        carried = {h: -sum(s[p, 2] for p in PADS_OF_HAND[h]) for h in ("lh", "rh")}  # shear y = weight
        measured = carried["rh"] / (carried["lh"] + carried["rh"])
        expected = load_share(info["hidden"]["com_offset"], "rh")
        assert measured == pytest.approx(expected, abs=0.05), (seed, info["hidden"])
        shares.append(measured)
    env.close()
    assert len(shares) >= 6
    assert max(shares) - min(shares) > 0.2  # the centre of mass really moves the load


@pytest.mark.parametrize("task", TASKS)
def test_a_seed_gives_the_same_episode_whatever_ran_before(task):
    env = make_env(task, image_size=16)
    expert = make_expert(task, env)

    def episode(seed: int) -> list[np.ndarray]:
        obs, _ = env.reset(seed=seed)
        expert.reset()
        frames = []
        for _ in range(30):
            frames += [obs["proprio"], obs["tactile"], obs["images"]["top"]]
            obs, *_ = env.step(expert.act(obs))
        return frames

    first = episode(7)
    for other in (1, 2, 3):
        episode(other)
    for a, b in zip(first, episode(7), strict=True):
        np.testing.assert_array_equal(a, b)
    env.close()


def test_hidden_parameters_do_not_accumulate_across_resets():
    env = make_env("lift_can", render=False)
    model = env.unwrapped.physics.model
    env.reset(seed=5)
    inertia = model.body("can").inertia.copy()
    for seed in range(30):
        env.reset(seed=seed)
    env.reset(seed=5)
    np.testing.assert_array_equal(model.body("can").inertia, inertia)
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_a_physics_blow_up_ends_the_episode_with_its_own_reason(task):
    env = make_env(task, render=False)
    env.reset(seed=0)
    physics = env.unwrapped.physics
    physics.data.qvel[0] = 1e11  # beyond MuJoCo's limit: it warns BADQVEL and resets the state
    _, reward, terminated, truncated, info = env.step(np.zeros(16, np.float32))
    assert terminated and not info["success"] and reward == 0.0
    assert info["failure"] == "unstable_badqvel"
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(16, np.float32))
    assert info["warnings"] == {} and info["failure"] is None  # a reset clears it
    env.close()
