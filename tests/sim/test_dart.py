"""DART: the simulator executes noisy commands, the dataset keeps the expert's clean labels, the
manifest says the noise, resuming refuses another noise, and failed noisy episodes stay trainable."""

import json

import numpy as np
import pytest

from tacforcing.sim.collect import collect
from tacforcing.sim.dart import ARM_CHANNELS, GRIP_CHANNELS, ExecutionNoise
from tacforcing.sim.dataset import open_dataset, relabelled, write_manifest
from tacforcing.sim.spec import ACTION_NAMES
from tests.expert_labels import expert_replay

SIZE = 16
NOISE = ExecutionNoise(grip_mm=1.0, arm_mm=0.5)


def test_noise_moves_only_grip_and_wrist_position_channels():
    action = np.linspace(-0.1, 0.1, len(ACTION_NAMES)).astype(np.float32)
    draws = np.stack([NOISE.apply(action, NOISE.generator(s)) - action for s in range(400)])
    rotations = [i for i in range(len(ACTION_NAMES)) if i not in GRIP_CHANNELS + ARM_CHANNELS]
    assert rotations and np.all(draws[:, rotations] == 0)
    assert draws[:, list(GRIP_CHANNELS)].std() == pytest.approx(1e-3, rel=0.1)
    assert draws[:, list(ARM_CHANNELS)].std() == pytest.approx(0.5e-3, rel=0.1)
    assert abs(draws[:, list(GRIP_CHANNELS)].mean()) < 1e-4  # zero-mean
    assert np.array_equal(action, np.linspace(-0.1, 0.1, len(ACTION_NAMES)).astype(np.float32))
    with pytest.raises(ValueError, match="grip_mm"):
        ExecutionNoise(grip_mm=-1.0)


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    out = tmp_path_factory.mktemp("dart")
    collect(["lift_can"], 2, str(out), seed=3, image_size=SIZE, progress=False, noise=NOISE)
    return out


def test_labels_are_the_experts_clean_commands_on_the_noisy_states(noisy, tmp_path):
    ds = open_dataset(noisy)
    ep = ds.load(0)
    assert np.array_equal(ep["actions"], expert_replay("lift_can", 3, ep["tactile"]))
    collect(["lift_can"], 1, str(tmp_path), seed=3, image_size=SIZE, progress=False)
    clean = open_dataset(tmp_path).load(0)
    steps = min(len(clean["proprio"]), len(ep["proprio"]))
    moved = np.abs(clean["proprio"][:steps] - ep["proprio"][:steps]).max()
    assert moved > 1e-4  # the noise was executed: the states differ from the clean episode's
    assert ds.episodes[0]["execution_noise"] == NOISE.record()
    assert json.loads((noisy / "manifest.json").read_text())["execution_noise"] == NOISE.record()


def test_resume_keeps_the_noise_and_refuses_another(noisy):
    before = open_dataset(noisy).episodes
    after = collect(["lift_can"], 2, str(noisy), seed=3, image_size=SIZE, progress=False, noise=NOISE)
    assert after["episodes"] == before  # nothing recorded again
    with pytest.raises(ValueError, match="execution noise"):
        collect(["lift_can"], 3, str(noisy), seed=3, image_size=SIZE, progress=False)


def test_failed_relabelled_episodes_are_trained_on_failed_clean_ones_are_not(tmp_path):
    from tacforcing.server.training.data import load_episodes
    from tacforcing.server.training.random_demos import write_random_demos

    root = tmp_path / "demos"
    write_random_demos(root, episodes=3)
    manifest = json.loads((root / "manifest.json").read_text())
    for entry in manifest["episodes"]:
        entry["success"] = False
    manifest["episodes"][1]["execution_noise"] = NOISE.record()
    manifest["episodes"][2]["executor"] = "policy"
    write_manifest(root, manifest)
    assert [relabelled(e) for e in manifest["episodes"]] == [False, True, True]
    assert len(load_episodes(str(root))) == 2
