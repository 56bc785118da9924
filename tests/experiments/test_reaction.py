"""The expert beside the policy: replays of its plan state reproduce what it did, its own touch-swap
sensitivity, and reaction latencies measured against a held-touch counterfactual."""

from dataclasses import replace

import numpy as np
import pytest

from experiments.offline_metrics import expert_chunks, offline_metrics
from experiments.reaction import expert_replay, held_touch, latency, onsets, reaction_record
from tacforcing.server.model import TacForcingPolicy
from tacforcing.server.model.tacforcing import TacForcingModel
from tests.client.conftest import K, safe_norm, sim_config

pytest.importorskip("mujoco")


def policy(mode: str) -> TacForcingPolicy:
    import torch

    torch.manual_seed(0)
    config = replace(sim_config(), mode=mode)
    return TacForcingPolicy(TacForcingModel(config), safe_norm(config))


@pytest.mark.parametrize("task", ["lift_can", "insert_peg"])
def test_a_replay_with_the_recorded_touch_reproduces_the_experts_commands(task):
    chunks = expert_chunks(task, range(2), num_blocks=K, block=5, image_size=16)
    assert any(c.reacted.any() for c in chunks)
    for c in chunks:  # seed 0's privileged state, though the environment now holds seed 1's end
        replayed = expert_replay(c.expert, c.touch, 5).reshape(K * 5, -1)
        inside = min(K * 5, len(c.expert.privileged) - c.start)
        assert np.array_equal(replayed[:inside], c.actions[:inside])


def test_reaction_latency_against_the_held_touch():
    assert onsets(np.array([False, True, True, False, True])) == [1, 4]
    touch = np.arange(4.0)[:, None]
    assert held_touch(touch, 2)[:, 0].tolist() == [0.0, 1.0, 1.0, 1.0]
    assert latency(np.array([0.0, 0.2, 0.6, 1.0]), 0.5) == 2 and latency(np.zeros(3), 0.5) is None
    zeros = np.zeros((4, 5, 16))
    expert_own = zeros.copy()
    expert_own[2:, :, 6] = 1.0  # the expert's grip moves from onset k = 2's first step
    policy_own = zeros.copy()
    policy_own.reshape(20, 16)[13:, 6] = 1.0  # the policy's three steps later
    rec = reaction_record(expert_own, zeros, policy_own, zeros, 2, np.ones(16))
    assert rec == {
        "expert_latency": 0,
        "policy_latency": 3,
        "expert_size": 1.0,
        "policy_size": 0.4,
        "policy_gain": 0.4,
    }
    wrong_way = reaction_record(expert_own, zeros, -policy_own, zeros, 2, np.ones(16))
    assert wrong_way["policy_latency"] == 3 and wrong_way["policy_gain"] == -0.4
    blind = reaction_record(expert_own, zeros, zeros, zeros, 2, np.ones(16))
    assert blind["policy_latency"] is None and blind["policy_size"] == 0.0
    assert reaction_record(zeros, zeros, policy_own, zeros, 2, np.ones(16)) is None
    drifting = expert_own.copy()
    drifting[3] = 5.0  # the plans drift apart after the onset's block: the reference stays block 2's
    assert reaction_record(drifting, zeros, policy_own, zeros, 2, np.ones(16))["expert_latency"] == 0


@pytest.mark.parametrize(("mode", "reads"), [("base", False), ("tacforcing", True)])
def test_policy_and_expert_side_by_side(mode, reads):
    report = offline_metrics(policy(mode), ["lift_can"], range(3))["lift_can"]
    assert set(report["rms_error_mm"]) == {"grip", "arm"} and min(report["rms_error_mm"].values()) > 0
    expert = np.array(report["expert_swap_sensitivity_per_block"])
    assert expert[0] == 0.0 and expert[1:].max() > 0  # the expert reads the swapped touch
    assert (report["swap_ratio"] > 0) == reads
    reaction = report["reaction"]
    assert reaction["onsets"] >= 1 and reaction["expert_latency_steps_median"] >= 0
    assert (reaction["size_ratio_policy_to_expert"] > 0) == reads
