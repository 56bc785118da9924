"""EATA: only block k* sees the current touch (one layer: exactly; deeper: through block k* only)."""

import pytest
import torch

from tacforcing.server.model import tiny_config
from tacforcing.server.model.masks import expert_mask

from .helpers import make_inputs, make_model


def velocity_for_touch(model, ctx, noisy, steps, touch):
    prefix_kv = model.expert.cond_kv(model.encode_context(ctx))
    return model.velocity(noisy, steps, prefix_kv, model.tactile_kv(touch))


@pytest.mark.parametrize("k_star", [1, 2, 4])
def test_one_layer_eata_outside_block_unchanged_when_touch_changes(k_star):
    cfg = tiny_config(mode="tacforcing", expert_layers=1)
    model = make_model(cfg)
    ctx, frames, noise = make_inputs(cfg)
    steps = torch.full((2,), (k_star - 1) * cfg.steps_per_block, dtype=torch.long)
    a = velocity_for_touch(model, ctx, noise, steps, frames[:, 0])
    b = velocity_for_touch(model, ctx, noise, steps, frames[:, 1] * 5)
    inside = slice((k_star - 1) * cfg.block_size, k_star * cfg.block_size)
    outside = torch.ones(cfg.horizon, dtype=torch.bool)
    outside[inside] = False
    assert torch.allclose(a[:, outside], b[:, outside], atol=1e-6)
    assert (a[:, inside] - b[:, inside]).abs().max() > 1e-4


def test_no_eata_every_block_sees_touch():
    cfg = tiny_config(mode="no_eata", expert_layers=1)
    model = make_model(cfg)
    ctx, frames, noise = make_inputs(cfg)
    steps = torch.zeros(2, dtype=torch.long)
    a = velocity_for_touch(model, ctx, noise, steps, frames[:, 0])
    b = velocity_for_touch(model, ctx, noise, steps, frames[:, 1] * 5)
    per_block = (a - b).abs().view(2, cfg.num_blocks, -1).amax(dim=(0, 2))
    assert torch.all(per_block > 1e-4)


def test_two_layers_leak_unless_strict_isolation():
    ctx_args = dict(mode="tacforcing", expert_layers=2)
    for strict, leaks in ((False, True), (True, False)):
        cfg = tiny_config(strict_isolation=strict, **ctx_args)
        model = make_model(cfg)
        ctx, frames, noise = make_inputs(cfg)
        steps = torch.zeros(2, dtype=torch.long)
        a = velocity_for_touch(model, ctx, noise, steps, frames[:, 0])
        b = velocity_for_touch(model, ctx, noise, steps, frames[:, 1] * 5)
        far = (a - b)[:, cfg.block_size :].abs().max().item()
        assert (far > 1e-5) == leaks, (strict, far)


def test_mask_shape_of_visibility():
    cfg = tiny_config(mode="tacforcing")  # K=4, B=2, M=2
    mask = expert_mask(cfg, torch.tensor([2]), prefix_len=3)[0, 0]
    assert mask.shape == (8, 3 + 2 + 8)
    sees_touch = mask[:, 3:5] == 0
    assert sees_touch[:, 0].tolist() == [False, False, True, True, False, False, False, False]
    assert torch.all(mask[:, :3] == 0) and torch.all(mask[:, 5:] == 0)
    base = expert_mask(tiny_config(mode="base"), torch.tensor([2]), prefix_len=3)
    assert base.shape[-1] == 3 + 8 and torch.all(base == 0)
    full = expert_mask(tiny_config(mode="no_eata"), torch.tensor([2]), prefix_len=3)
    assert torch.all(full == 0)
