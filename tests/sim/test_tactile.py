"""Tactile sanity: no contact gives zero maps, pressing harder goes deeper, sliding shows slip."""

import numpy as np
import pytest

from tacforcing.sim import SPEC, make_env

RH_THUMB, RH_INDEX = 2, 3


@pytest.fixture()
def env():
    e = make_env("lift_can", seed=0, render=False)
    e.reset()
    yield e
    e.close()


def _pinch(env, closure: float, steps: int = 10, dz: float = -0.11) -> dict:
    """Right hand down around the can, fingers closed to `closure` (m)."""
    action = np.zeros(SPEC.action_dim, np.float32)
    action[8 + 2] = dz
    for _ in range(12):
        obs, *_ = env.step(action)
    action[8 + 6 : 8 + 8] = closure
    for _ in range(steps):
        obs, *_ = env.step(action)
    return obs


def test_no_contact_gives_zero_maps(env):
    for _ in range(5):
        obs, *_ = env.step(np.zeros(SPEC.action_dim, np.float32))
    assert np.all(obs["tactile"] == 0.0)


def test_pressing_harder_goes_deeper(env):
    light = _pinch(env, 0.022 + 0.004)["tactile"][RH_THUMB:, 0].sum()
    env.reset(seed=0)
    hard = _pinch(env, 0.022 + 0.04)["tactile"][RH_THUMB:, 0].sum()
    assert light > 0.0
    assert hard > 2 * light


def test_sliding_shows_slip(env):
    obs = _pinch(env, 0.022 + 0.002)  # light pinch: the can stays on the table while the hand rises
    assert obs["tactile"][RH_THUMB:, 1].max() < 0.005  # sticking: below the 5 mm/s slip threshold
    action = np.zeros(SPEC.action_dim, np.float32)
    action[8 + 2], action[8 + 6 : 8 + 8] = -0.11, 0.024
    slips = []
    for k in range(6):
        action[8 + 2] = -0.11 + 0.005 * (k + 1)
        obs, *_ = env.step(action)
        slips.append(obs["tactile"][RH_THUMB:, 1].max())
    assert max(slips) > 0.01
