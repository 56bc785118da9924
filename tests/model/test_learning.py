"""A small learning test: block k's correct action depends on the touch felt after block k−1.

Only a policy that reads touch during the chunk can know it; ``tacforcing`` must learn it clearly
better than ``base`` (no touch) and ``fixed_tactile`` (touch of the chunk's start only).
"""

from __future__ import annotations

import time

import torch

from tacforcing.server.model import ContextInputs, TacForcingModel, tiny_config

AMPLITUDE = 0.6  # correction size in normalised action units


def synthetic_batch(
    config, batch: int, g: torch.Generator, amplitude: float = AMPLITUDE
) -> dict[str, torch.Tensor]:
    """Touch frame k encodes c_k ∈ [−1, 1] as normal force; block k+1's actions are amplitude·c_k."""
    k, m, c, (h, w) = config.num_blocks, config.num_fingertips, config.tactile_channels, config.tactile_size
    codes = torch.rand(batch, k, generator=g) * 2 - 1
    frames = torch.zeros(batch, k, m, c, h, w)
    frames[:, :, :, 0] = ((codes + 1.2) * 0.05).view(batch, k, 1, 1, 1)  # normal force per taxel (N)
    actions = (amplitude * codes).repeat_interleave(config.block_size, dim=1)
    actions = actions.unsqueeze(-1).expand(batch, config.horizon, config.action_dim).contiguous()
    ih, iw = config.image_size
    return {
        "images": torch.rand(batch, len(config.cameras), 3, ih, iw, generator=g),
        "proprio": torch.zeros(batch, config.proprio_dim),
        "instruction": torch.ones(batch, config.max_instruction_bytes, dtype=torch.long),
        "actions": actions,
        "tactile": frames,
    }


def train(mode: str, steps: int, seed: int = 0, amplitude: float = AMPLITUDE, **config) -> TacForcingModel:
    cfg = tiny_config(
        mode=mode,
        num_blocks=4,
        block_size=2,
        steps_per_block=2,
        action_dim=2,
        d_model=64,
        expert_layers=2,
        **config,
    )
    torch.manual_seed(seed)
    model = TacForcingModel(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3)
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        loss, _ = model.compute_loss(synthetic_batch(cfg, 64, g, amplitude), generator=g)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model.eval()


def per_block_error(
    model: TacForcingModel, episodes: int = 256, amplitude: float = AMPLITUDE
) -> torch.Tensor:
    """Closed-loop streaming: push frame k−1 before block k; mean squared error per block."""
    cfg = model.config
    batch = synthetic_batch(cfg, episodes, torch.Generator().manual_seed(123), amplitude)
    ctx = ContextInputs(batch["images"], batch["proprio"], batch["instruction"])
    noise = torch.randn(episodes, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(7))
    state, block = model.start(ctx, batch["tactile"][:, 0], noise)
    blocks = [block]
    for k in range(1, cfg.num_blocks):
        state, block = model.step(state, batch["tactile"][:, k])
        blocks.append(block)
    err = (torch.cat(blocks, 1) - batch["actions"]) ** 2
    return err.view(episodes, cfg.num_blocks, -1).mean(dim=(0, 2))


def test_tacforcing_learns_execution_time_touch_better_than_base():
    t0 = time.perf_counter()
    errors = {
        mode: per_block_error(train(mode, steps=400)) for mode in ("base", "fixed_tactile", "tacforcing")
    }
    chance = AMPLITUDE**2 / 3  # variance of AMPLITUDE·U[−1, 1]: what a touch-blind policy is left with
    print(
        {m: [round(v, 4) for v in e.tolist()] for m, e in errors.items()}, f"{time.perf_counter() - t0:.0f}s"
    )
    later = slice(1, None)  # blocks 2…K: only execution-time touch tells them apart
    assert errors["tacforcing"][later].mean() < 0.5 * errors["base"][later].mean()
    assert errors["tacforcing"][later].mean() < 0.5 * errors["fixed_tactile"][later].mean()
    assert errors["base"][later].mean() > 0.5 * chance
    assert errors["fixed_tactile"][0] < 0.5 * errors["base"][0]  # block 1 is what fixed touch can know
