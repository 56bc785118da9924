"""The block schedule's numbers (paper eq. 4/5) and the schedule window."""

from fractions import Fraction

import pytest
import torch

from tacforcing.server.model import tiny_config
from tacforcing.server.model.schedule import active_blocks, block_flow_times, next_block, schedule_table


def paper_lambda(k: int, n: int, S: int) -> float:
    return float(min(Fraction(n, k * S), 1))


def test_paper_schedule_k10_s2_every_value():
    cfg = tiny_config(num_blocks=10, block_size=5, steps_per_block=2)
    table = schedule_table(cfg)
    assert table.shape == (21, 10)
    for n in range(21):
        for k in range(1, 11):
            assert table[n, k - 1].item() == pytest.approx(paper_lambda(k, n, 2), abs=1e-12)


def test_completion_exactly_at_kS_monotone_and_finished_never_move():
    cfg = tiny_config(num_blocks=10, block_size=5, steps_per_block=2)
    table = schedule_table(cfg)
    for k in range(1, 11):
        assert table[k * 2 - 1, k - 1] < 1.0
        assert table[k * 2, k - 1] == 1.0  # exactly, not approximately
        assert torch.all(table[k * 2 :, k - 1] == 1.0)
    assert torch.all(table[1:] >= table[:-1])
    assert torch.all(table[0] == 0.0)


def test_window_tables_by_hand():
    # K = 3, S = 1: rows are n = 0..3, columns blocks 1..3
    w1 = schedule_table(tiny_config(num_blocks=3, steps_per_block=1, window=1))
    assert w1.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]]
    w2 = schedule_table(tiny_config(num_blocks=3, steps_per_block=1, window=2))
    assert w2.tolist() == [[0, 0, 0], [1, 0.5, 0], [1, 1, 0.5], [1, 1, 1]]
    w3 = schedule_table(tiny_config(num_blocks=3, steps_per_block=1, window=3))
    assert torch.allclose(
        w3, torch.tensor([[0, 0, 0], [1, 0.5, 1 / 3], [1, 1, 2 / 3], [1, 1, 1]], dtype=torch.float64)
    )


def test_window_k_is_the_paper_schedule():
    a = schedule_table(tiny_config(num_blocks=6, steps_per_block=3, window=6))
    b = schedule_table(tiny_config(num_blocks=6, steps_per_block=3, window=None))
    assert torch.equal(a, b)


def test_active_blocks_exclude_finished_and_unstarted():
    cfg = tiny_config(num_blocks=4, steps_per_block=2, window=1)
    act = active_blocks(cfg, torch.tensor([0, 1, 2, 7]))
    assert act.tolist() == [[1, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
    paper = active_blocks(tiny_config(num_blocks=4, steps_per_block=2), torch.tensor([0, 3]))
    assert paper.tolist() == [[1, 1, 1, 1], [0, 1, 1, 1]]


def test_next_block_and_synchronous_schedule():
    cfg = tiny_config(num_blocks=4, steps_per_block=2)
    assert next_block(cfg, torch.tensor([0.0, 1.9, 2.0, 7.99, 8.0])).tolist() == [1, 1, 2, 4, 4]
    sync = schedule_table(tiny_config(mode="base", num_blocks=4, steps_per_block=2))
    assert torch.allclose(sync[:, 0], torch.arange(9, dtype=torch.float64) / 8)
    assert torch.all(sync == sync[:, :1])


def test_training_lambda_matches_eq5():
    cfg = tiny_config(num_blocks=5, steps_per_block=3)
    p = torch.rand(100, dtype=torch.float64)
    lam = block_flow_times(cfg, p * cfg.total_steps)
    k = torch.arange(1, 6, dtype=torch.float64)
    assert torch.allclose(lam, torch.clamp(5 * p.unsqueeze(-1) / k, max=1.0))
