"""Offline metrics: expert chunks carry touch per block and reaction flags; a touch-blind arm does not
move when execution-time touch is swapped, a streaming arm does."""

from dataclasses import replace

import numpy as np
import pytest

from experiments.offline_metrics import expert_chunks, offline_metrics
from tacforcing.server.model import TacForcingPolicy
from tacforcing.server.model.tacforcing import TacForcingModel
from tests.client.conftest import K, safe_norm, sim_config


def policy(mode: str) -> TacForcingPolicy:
    import torch

    torch.manual_seed(0)
    config = replace(sim_config(), mode=mode)
    return TacForcingPolicy(TacForcingModel(config), safe_norm(config))


def test_expert_chunks_are_block_aligned_with_reactions():
    chunks = expert_chunks("lift_can", range(3), num_blocks=K, block=5, image_size=16)
    assert chunks and all(c.start % (K * 5) == 0 for c in chunks)
    assert chunks[0].touch.shape == (K, 4, 5, 16, 16) and chunks[0].actions.shape == (K * 5, 16)
    assert any(c.reacted.any() for c in chunks)  # the expert regrips on slip somewhere
    assert chunks[0].observation["images"]["top"].max() > 0  # rendered at the chunk start


@pytest.mark.parametrize(("mode", "moves"), [("base", False), ("tacforcing", True)])
def test_touch_swap_moves_only_arms_that_read_execution_time_touch(mode, moves):
    report = offline_metrics(policy(mode), ["lift_can"], range(2))["lift_can"]
    assert len(report["per_block_error"]) == K and report["chunks"] >= 2
    swap = np.array(report["swap_sensitivity_per_block"])
    assert swap[0] == 0.0  # block 1 is made before any swapped touch arrives
    assert (swap[1:].max() > 1e-4) == moves
