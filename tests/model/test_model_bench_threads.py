"""`bench model`'s one-thread / all-threads comparison (where the server's --parallel-from lies)."""

from __future__ import annotations

import torch

from tacforcing.server.benchmarks.model_bench import _threads_step_ms, print_report
from tacforcing.server.model import random_policy, tiny_config


def test_threads_comparison_times_both_counts_and_restores_the_threads():
    policy = random_policy(tiny_config(), seed=0)
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        figures = _threads_step_ms(policy, sessions=3, repeats=2, threads=2)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    assert figures["one_thread_ms"] > 0 and figures["all_threads_ms"] > 0
    assert figures["speedup"] == figures["one_thread_ms"] / figures["all_threads_ms"]
    assert policy.model.batch_invariant is False  # as run_model_bench leaves its other figures


def test_the_report_prints_a_line_per_batch(capsys):
    report = {
        "device": "cpu",
        "torch_threads": 2,
        "config": {"mode": "tacforcing", "num_blocks": 10, "block_size": 5, "steps_per_block": 2},
        "params": {"total": 1},
        **dict.fromkeys(
            ("chunk_start_ms", "streaming_ms_per_block", "replan_ms_per_block", "streaming_over_replan"), 1.0
        ),
        "streaming_ms_per_block_window_1": 1.0,
        "state_bytes_per_session": 1,
        "batched_step": {},
        "threads_step_most": 2,
        "threads_step": {"1": {"one_thread_ms": 10.0, "all_threads_ms": 12.5, "speedup": 0.8}},
        "bench_s": 1.0,
    }
    print_report(report)
    assert "push of  1 sessions, 1 / 2 torch threads" in capsys.readouterr().out
