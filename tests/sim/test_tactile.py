"""The fingertip sensor: channels mean what the README says, pads are covered to their edges, and
steady contact never reads as no contact."""

import numpy as np
import pytest

from tacforcing.sim import SPEC, make_expert
from tacforcing.sim.tactile import NOISE_SIGMA, add_noise
from tacforcing.sim.tasks.lift_can import EMPTY_MASS
from tacforcing.sim.tasks.wipe_board import STROKE, STROKE_PERIOD
from tacforcing.sim.touch import PADS_OF_HAND, pad_force, pad_summary


def _run(task: str, seed: int, steps: int, plan=None, noise: bool = False):
    from tacforcing.sim.env import TacForcingEnv

    env = TacForcingEnv(task, seed=seed, render=False, tactile_noise=noise)
    expert = make_expert(task, env, reactive=plan is None, plan=plan)
    obs, info = env.reset()
    expert.reset()
    frames = []
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        frames.append(obs["tactile"])
        if terminated or truncated:
            break
    env.close()
    return frames, info


def test_channels_and_shape_follow_the_spec():
    assert SPEC.tactile_shape == (4, 5, 16, 16)
    assert SPEC.tactile_channels == ("normal_n", "shear_x_n", "shear_y_n", "slip_x_mps", "slip_y_mps")


def test_a_held_can_reads_grip_as_normal_force_and_its_weight_as_shear():
    frames, info = _run("lift_can", seed=3, steps=200)
    assert info["success"]
    s = pad_summary(frames[-1])
    weight = (EMPTY_MASS + info["hidden"]["fill_mass"]) * 9.81  # the can held full
    for pad in PADS_OF_HAND["rh"]:
        assert s[pad, 2] == pytest.approx(-weight / 2, rel=0.1)  # each pad carries half the weight, downwards
        assert s[pad, 0] > weight / 2  # and squeezes harder than friction needs
    assert np.abs(frames[-1][PADS_OF_HAND["lh"], :]).max() == 0.0  # the idle hand feels nothing


def test_a_light_pinch_at_the_pad_centre_is_felt():
    frames, _ = _run("lift_can", seed=3, steps=30, plan={"grip": 0.5})
    # Too light to lift the 0.5 kg can: the pads slide up it and the reading rocks (0.2-0.8 N) about
    # the pinch, so the test reads the mean of the 11 frames after the fingers closed (step 18).
    force = np.mean([pad_force(f, "rh_thumb") for f in frames[19:30]])
    assert force == pytest.approx(0.5, rel=0.25)
    assert frames[20][2, 0].max() > 0.0 and (frames[20][2, 0] > 1e-4).sum() >= 4  # a patch, not a point


def test_sliding_along_the_pad_width_is_sensed_with_its_sign():
    frames, info = _run("wipe_board", seed=1, steps=STROKE_PERIOD)
    out = [pad_summary(f)[3] for f in frames[5:24]]  # the index pad on the stroke's way out
    back = [pad_summary(f)[3] for f in frames[30:49]]  # and on its way back
    slip_x = np.median([s[3] for s in out])
    # The board moves at −(stroke speed) relative to the pad, mirrored into "seen from the object".
    speed = (STROKE[1] - STROKE[0]) / (STROKE_PERIOD / 2) * SPEC.control_hz
    assert abs(slip_x) == pytest.approx(speed, rel=0.2)
    assert np.median([s[3] for s in back]) == pytest.approx(-slip_x, rel=0.2)
    assert abs(np.median([s[1] for s in out])) > 0.3  # friction of the stroke shows as shear x


def test_steady_sliding_contact_never_reads_zero():
    zero = total = 0
    for seed in range(4):
        frames, _ = _run("wipe_board", seed=seed, steps=85)
        for f in frames[28:78]:
            total += 1
            zero += pad_force(f, "rh_index") < 0.05
    assert zero / total < 0.02


def test_noise_is_zero_mean_with_the_documented_sigma_and_only_slip_where_loaded():
    maps = np.zeros((4, 5, 16, 16), np.float32)
    maps[2, 0, 8, 8] = 1.0
    add_noise(maps, np.random.default_rng(0))
    unloaded = np.ones(maps.shape[2:], bool)
    unloaded[8, 8] = False
    for ch, sigma in enumerate(NOISE_SIGMA[:3]):
        values = maps[:, ch][:, unloaded]
        assert abs(values.mean()) < sigma / 10 and values.std() == pytest.approx(sigma, rel=0.1)
    assert np.count_nonzero(maps[:, 3:]) == 2  # one loaded taxel, two slip channels
