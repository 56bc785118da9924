"""Hidden physics acts as a real object's would, is set from the seed alone, and a broken simulation
ends the episode (contract over every task, through the public environment API)."""

import numpy as np
import pytest

from tacforcing.sim import TASKS, make_env, make_expert
from tacforcing.sim.tasks import wipe_board
from tacforcing.sim.tasks.lift_bar import combined_com, load_share
from tacforcing.sim.tasks.lift_can import EMPTY_MASS
from tacforcing.sim.tasks.wipe_board import BASE_FRICTION, STICKY_STEPS, board_drag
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
    for seed in SEEDS:
        env.reset(seed=seed)
        assert _free_fall(env, FREE_BODY[task]) == pytest.approx(-9.81, rel=0.01)
    env.close()


def _hold(env, expert, seed: int) -> tuple[dict, np.ndarray]:
    obs, info = env.reset(seed=seed)
    expert.reset()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        done = terminated or truncated
    return info, obs["tactile"]


def _carried(touch: np.ndarray, hand: str) -> float:
    s = pad_summary(touch)
    return -sum(s[p, 2] for p in PADS_OF_HAND[hand])  # shear y: the weight the pads hold up


def test_the_poured_mass_weighs_on_the_pads_like_the_can_itself():
    env = make_env("lift_can", render=False)
    expert = make_expert("lift_can", env)
    for seed in (20, 21, 22):
        info, touch = _hold(env, expert, seed)
        assert info["success"], info
        expected = (EMPTY_MASS + info["hidden"]["fill_mass"]) * 9.81
        assert _carried(touch, "rh") == pytest.approx(expected, rel=0.05), (seed, info["hidden"])
    env.close()


def test_lift_bar_load_share_follows_where_the_hidden_load_landed():
    env = make_env("lift_bar", render=False)
    expert = make_expert("lift_bar", env)
    shares = []
    for seed in range(20, 28):
        info, touch = _hold(env, expert, seed)
        assert info["success"], (seed, info["failure"], info["hidden"])
        h = info["hidden"]
        measured = _carried(touch, "rh") / (_carried(touch, "lh") + _carried(touch, "rh"))
        expected = load_share(combined_com(h["fill_mass"], h["load_x"]), "rh")
        assert measured == pytest.approx(expected, abs=0.05), (seed, h)
        shares.append(measured)
    env.close()
    assert max(shares) - min(shares) > 0.2  # where the load lands really moves the load


def _friction_felt(env, expert, seed: int) -> tuple[dict, list[float]]:
    """The pad's drag over its normal force from the contact solution, per control step (touch-free)."""
    obs, info = env.reset(seed=seed)
    expert.reset()
    physics, ratios, done = env.unwrapped.physics, [], False
    pad, board = physics.geom_ids("rh_index_pad"), physics.geom_ids("board")
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        ratios.append(board_drag(physics) / max(physics.contact_force(pad, board), 1e-9))
        done = terminated or truncated
    return info, ratios


def test_the_setting_polish_drags_on_the_pad_as_its_hidden_friction_says(monkeypatch):
    """Pressed at one closure, the pad drags at the fresh polish's friction until the hidden onset
    and at the set polish's once it has set: the hidden change acts on the contact, not on a label."""
    env = make_env("wipe_board", render=False)
    expert = make_expert("wipe_board", env, reactive=False)
    for seed in (20, 21, 22):
        assert _friction_felt(env, expert, seed)[0]["failure"] == "smeared"  # too hard once it has set
    monkeypatch.setattr(wipe_board, "MIN_IN_BAND", 0.0)  # no early end: follow the whole rise
    for seed in (20, 21, 22):
        info, ratios = _friction_felt(env, expert, seed)
        onset, sticky = int(info["hidden"]["sticky_onset"]), info["hidden"]["sticky_friction"]
        assert np.median(ratios[5:onset]) == pytest.approx(BASE_FRICTION, rel=0.05), seed
        set_polish = ratios[onset + STICKY_STEPS :]
        assert set_polish and np.median(set_polish) == pytest.approx(sticky, rel=0.05), (seed, info)
    env.close()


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
    physics = env.unwrapped.physics
    env.reset(seed=5)
    inertia, friction = physics.model.body("can").inertia.copy(), physics.model.geom("can").friction.copy()
    for seed in range(30):
        env.reset(seed=seed)
        for _ in range(3):  # a load applied during an episode does not outlive it either
            env.step(np.zeros(16, np.float32))
        physics.set_external_force("can", [0.0, 0.0, -5.0])
    env.reset(seed=5)
    np.testing.assert_array_equal(physics.model.body("can").inertia, inertia)
    np.testing.assert_array_equal(physics.model.geom("can").friction, friction)
    assert not physics.data.xfrc_applied.any()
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


def test_proprioception_reads_the_wrist_at_the_flange_and_the_fingers_at_their_joints():
    """The filled can sags the compliant wrist mount by millimetres; the flange does not see it (the
    arm's encoders sit before the mount), while the finger joints still report where they are."""
    from tacforcing.sim import make_env, make_expert
    from tacforcing.sim.spec import ACTION_NAMES, PROPRIO_NAMES, WRIST_NAMES

    env = make_env("lift_can", render=False, tactile=True)
    expert = make_expert("lift_can", env)
    obs, info = env.reset(seed=3)
    expert.reset()
    physics = env.unwrapped.physics
    end = int(info["hidden"]["fill_onset"]) + 35
    for _ in range(end):
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        assert not (terminated or truncated), info
    z = PROPRIO_NAMES.index("rh_z_pos")
    sag = (
        physics.targets()[ACTION_NAMES.index("rh_z")]
        - physics.data.qpos[physics.model.joint("rh_z").qposadr[0]]
    )
    assert sag > 0.004  # the full can hangs on the mount's spring
    assert obs["proprio"][z] == np.float32(physics.targets()[ACTION_NAMES.index("rh_z")])
    thumb = PROPRIO_NAMES.index("rh_thumb_pos")
    assert obs["proprio"][thumb] == np.float32(physics.data.qpos[physics.model.joint("rh_thumb").qposadr[0]])
    assert len(WRIST_NAMES) == 6
    env.close()
