"""Evaluation: the same seeds give the same episodes over every transport; intervals are sane."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.server.evaluation.report import EpisodeResult, summarise, wilson_interval
from tacforcing.server.model import NormStats, TacForcingModel, TacForcingPolicy, tiny_config

pytest.importorskip("mujoco")


def sim_shaped_policy() -> TacForcingPolicy:
    from tacforcing.sim import ACTION_HIGH, ACTION_LOW

    cfg = tiny_config(
        action_dim=16,
        proprio_dim=32,
        cameras=("top", "left_wrist", "right_wrist"),
        image_size=(16, 16),
        num_fingertips=4,
        tactile_size=(16, 16),
        num_blocks=10,
        block_size=5,
        max_instruction_bytes=64,
    )
    norm = NormStats(
        action_mean=(ACTION_LOW + ACTION_HIGH) / 2,
        action_std=(ACTION_HIGH - ACTION_LOW) / 20,
        proprio_mean=np.zeros(32, np.float32),
        proprio_std=np.ones(32, np.float32),
        action_min=ACTION_LOW,
        action_max=ACTION_HIGH,
    )
    import torch

    torch.manual_seed(0)
    return TacForcingPolicy(TacForcingModel(cfg), norm, model_id="test")


def test_same_seeds_same_episodes_over_inproc_and_zmq():
    from tacforcing.server.evaluation.rollout import EvalPlan, evaluate

    policy = sim_shaped_policy()
    runs = {
        t: evaluate(policy, EvalPlan(["lift_can"], 1, transport=t), progress=False) for t in ("inproc", "zmq")
    }
    a, b = runs["inproc"][0], runs["zmq"][0]
    assert (a.steps, a.success, a.failure, a.holds) == (b.steps, b.success, b.failure, b.holds)
    assert a.steps > 0


def test_wilson_interval_and_summary():
    lo, hi = wilson_interval(0, 50)
    assert lo == 0.0 and 0.05 < hi < 0.09
    lo, hi = wilson_interval(25, 50)
    assert lo < 0.5 < hi and hi - lo < 0.3
    results = [
        EpisodeResult("a", i, i % 2 == 0, None if i % 2 == 0 else "dropped", 10, 1.0, [2.0]) for i in range(4)
    ]
    s = summarise(results)
    assert s["a"]["success_rate"] == 0.5 and s["a"]["failures"] == {"dropped": 2}


def test_two_workers_give_the_one_worker_results(tmp_path):
    """`eval --workers 2`: the same episodes, in the same order, as one process at one thread."""
    import torch

    from tacforcing.server.evaluation.rollout import EvalPlan, PolicySpec, evaluate, evaluate_in_workers
    from tacforcing.server.model.checkpoint import save_checkpoint

    policy = sim_shaped_policy()
    save_checkpoint(tmp_path / "ckpt", policy.model, policy.norm)
    spec = PolicySpec(str(tmp_path / "ckpt"))
    plan = EvalPlan(["lift_can", "wipe_board"], 2)
    before = torch.get_num_threads()
    torch.set_num_threads(1)  # the workers' count: numbers replay bit for bit at one thread count
    try:
        one = evaluate(spec.load(), plan, progress=False)
    finally:
        torch.set_num_threads(before)
    two = evaluate_in_workers(spec, plan, workers=2, progress=False)
    assert [(r.task, r.seed) for r in two] == [(t, 100_000 + i) for t in plan.tasks for i in range(2)]
    key = [(r.task, r.seed, r.success, r.failure, r.steps, r.holds) for r in one]
    assert key == [(r.task, r.seed, r.success, r.failure, r.steps, r.holds) for r in two]
