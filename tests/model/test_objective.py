"""Training targets and the unfinished-position loss on hand-built tensors (paper eq. 5 and 7)."""

import torch

from tacforcing.server.model import tiny_config
from tacforcing.server.model.objective import training_targets, unfinished_position_loss

from .helpers import make_inputs, make_model


def test_targets_by_hand_paper_schedule():
    cfg = tiny_config(num_blocks=4, block_size=2, action_dim=1)  # H = 8
    actions = torch.arange(8, dtype=torch.float32).view(1, 8, 1)
    noise = torch.full((1, 8, 1), -1.0)
    t = training_targets(cfg, actions, noise, torch.tensor([0.375]))  # Kp = 1.5
    lam = torch.tensor([1.0, 0.75, 0.5, 0.375]).repeat_interleave(2)  # min(1.5 / k, 1)
    expected = (1 - lam) * -1.0 + lam * torch.arange(8.0)
    torch.testing.assert_close(t.noisy.view(-1), expected)
    assert t.k_star.tolist() == [2]
    assert t.active.view(-1).tolist() == [0, 0, 1, 1, 1, 1, 1, 1]
    torch.testing.assert_close(t.velocity, actions - noise)


def test_targets_window_one_leaves_unstarted_blocks_pure_noise_and_lossless():
    cfg = tiny_config(num_blocks=4, block_size=2, action_dim=1, window=1)
    actions, noise = torch.ones(1, 8, 1), torch.zeros(1, 8, 1)
    t = training_targets(cfg, actions, noise, torch.tensor([0.375]))  # u = 1.5: block 2 half way
    assert t.noisy.view(-1).tolist() == [1, 1, 0.5, 0.5, 0, 0, 0, 0]
    assert t.active.view(-1).tolist() == [0, 0, 1, 1, 0, 0, 0, 0]


def test_synchronous_targets_share_one_time_and_train_every_position():
    cfg = tiny_config(mode="base", num_blocks=4, block_size=2, action_dim=1)
    t = training_targets(cfg, torch.ones(1, 8, 1), torch.zeros(1, 8, 1), torch.tensor([0.25]))
    assert torch.all(t.noisy == 0.25) and torch.all(t.active == 1)


def test_loss_averages_only_unfinished_positions():
    pred = torch.zeros(2, 4, 2)
    target = torch.tensor(
        [[[1.0, 1.0], [2.0, 0.0], [9.0, 9.0], [9.0, 9.0]], [[3.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]]
    )
    active = torch.tensor([[1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    # sample 0: (2 + 4) / 2 = 3; sample 1: 9 / 4 = 2.25; mean 2.625 — finished 9s are ignored
    assert unfinished_position_loss(pred, target, active).item() == 2.625


def test_compute_loss_uses_the_frame_of_k_star_and_gradients_flow():
    cfg = tiny_config(mode="tacforcing")
    model = make_model(cfg).train()
    ctx, frames, _ = make_inputs(cfg, batch=4)
    batch = {
        "images": ctx.images,
        "proprio": ctx.proprio,
        "instruction": ctx.instruction,
        "actions": torch.randn(4, cfg.horizon, cfg.action_dim),
        "tactile": frames,
    }
    loss, info = model.compute_loss(batch, generator=torch.Generator().manual_seed(0))
    loss.backward()
    assert torch.isfinite(loss) and info["per_block"].shape == (cfg.num_blocks,)
    assert model.tactile_encoder.proj[0].weight.grad.abs().sum() > 0
    # the selected frame is frames[k* − 1]
    picked = model._training_touch(frames, torch.tensor([1, 3, 4, 2]))
    torch.testing.assert_close(picked, frames[torch.arange(4), torch.tensor([0, 2, 3, 1])])


def test_progress_power_shifts_training_towards_the_first_blocks():
    torch.manual_seed(0)
    u = torch.rand(20000)
    cfg = tiny_config(num_blocks=10)
    paper = training_targets(cfg, torch.zeros(20000, cfg.horizon, 3), torch.zeros(20000, cfg.horizon, 3), u)
    skewed = training_targets(
        cfg, torch.zeros(20000, cfg.horizon, 3), torch.zeros(20000, cfg.horizon, 3), u**2
    )
    first = slice(0, cfg.block_size)
    assert abs(paper.active[:, first].mean().item() - 0.1) < 0.01  # block 1 trains on 1/K of the samples
    assert abs(skewed.active[:, first].mean().item() - 0.1**0.5) < 0.02
