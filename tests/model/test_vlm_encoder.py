"""The hf context encoder on a tiny random SmolVLM/Idefics3 folder: streaming equals the offline
reference, the checkpoint keeps the base weights' path (not the weights), cached features equal live
ones, and the GPU-side choices (device moves, dtype, autocast) hold without a GPU."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from tacforcing.client.errors import UsageError
from tacforcing.server.model import ModelConfig, load_checkpoint, save_checkpoint
from tacforcing.server.model.instructions import decode_instructions, encode_instructions
from tacforcing.server.model.normalization import NormStats
from tacforcing.server.model.policy import TacForcingPolicy, fake_observation
from tests.model.helpers import make_inputs, make_model, stream_chunk
from tests.vlm import vlm_config

pytest.importorskip("transformers")


@pytest.fixture(scope="module")
def vlm_model(tiny_vlm):
    return make_model(vlm_config(tiny_vlm))


@pytest.mark.parametrize("mode", ["tacforcing", "base"])
def test_vlm_streaming_equals_offline_reference(tiny_vlm, mode):
    model = make_model(vlm_config(tiny_vlm, mode=mode))
    ctx, frames, noise = make_inputs(model.config)
    reference = model.sample_reference(ctx, frames, noise)
    torch.testing.assert_close(stream_chunk(model, ctx, frames, noise), reference, rtol=1e-5, atol=1e-5)


def test_vlm_prefix_depends_on_images_and_instruction(vlm_model):
    ctx, _, _ = make_inputs(vlm_model.config, batch=1)
    with torch.no_grad():
        base = vlm_model.encode_context(ctx)
        other_text = vlm_model.encode_context(
            type(ctx)(ctx.images, ctx.proprio, encode_instructions(["b"], 16))
        )
        other_image = vlm_model.encode_context(type(ctx)(1 - ctx.images, ctx.proprio, ctx.instruction))
    assert base.shape == (1, vlm_model.context_encoder.num_tokens, vlm_model.config.d_model)
    assert not torch.allclose(base, other_text) and not torch.allclose(base, other_image)


def test_vlm_instruction_bytes_round_trip():
    texts = ["lift the can", "", "wipe é"]
    assert decode_instructions(encode_instructions(texts, 32)) == texts
    assert decode_instructions(encode_instructions(["é"], 1)) == [""]  # a cut character is dropped


def test_vlm_batched_sessions_equal_serial(tiny_vlm, vlm_model):
    cfg = vlm_model.config
    policy = TacForcingPolicy(vlm_model, NormStats.identity(cfg.action_dim, cfg.proprio_dim))
    rng = np.random.default_rng(0)
    pairs = [fake_observation(cfg, rng) for _ in range(2)]
    pairs[1][0]["instruction"] = "a longer instruction"
    states, blocks = policy.start_batch([o for o, _ in pairs], [t for _, t in pairs], [1, 2])
    for i, (obs, touch) in enumerate(pairs):
        state, block = policy.start(obs, touch, seed=i + 1)
        np.testing.assert_allclose(blocks[i], block, rtol=1e-5, atol=1e-5)
        assert states[i].nbytes() == state.nbytes()


def test_vlm_checkpoint_keeps_the_path_not_the_base_weights(tiny_vlm, vlm_model, tmp_path):
    folder = save_checkpoint(tmp_path / "ckpt", vlm_model, NormStats.identity(3, 4))
    saved = json.loads((folder / "config.json").read_text())
    assert saved["context_encoder"] == "hf" and saved["context_path"] == str(tiny_vlm)
    keys = load_file(str(folder / "model.safetensors"))
    assert keys.keys() == vlm_model.state_dict().keys()
    assert not any("backbone" in k for k in keys)
    assert (folder / "model.safetensors").stat().st_size < (tiny_vlm / "model.safetensors").stat().st_size

    moved = shutil.copytree(tiny_vlm, tmp_path / "elsewhere" / "tiny-idefics3")
    loaded, _, _ = load_checkpoint(folder, context_path=str(moved))  # what `serve --context-path` does
    assert loaded.config.context_path == str(moved)
    ctx, frames, noise = make_inputs(vlm_model.config)
    torch.testing.assert_close(
        stream_chunk(loaded, ctx, frames, noise), stream_chunk(vlm_model, ctx, frames, noise)
    )
    with pytest.raises(UsageError, match="no such VLM folder"):  # nothing is downloaded
        load_checkpoint(folder, context_path=str(tmp_path / "missing"))


@pytest.mark.parametrize("kind", ["smolvlm", "paligemma", None])
def test_a_folder_of_another_family_is_refused_in_one_line(tmp_path, kind):
    from tacforcing.server.model.hf_context import load_backbone

    (tmp_path / "config.json").write_text(json.dumps({"model_type": kind} if kind else {}))
    with pytest.raises(
        UsageError, match=f"holds a {kind!r} model; the hf context encoder takes model_type idefics3"
    ):
        load_backbone(tmp_path)


def test_vlm_old_configs_stay_scratch():
    old = ModelConfig().to_dict()
    del old["context_encoder"], old["context_path"]
    assert ModelConfig.from_dict(old).context_encoder == "scratch"
    assert ModelConfig().context_name == "scratch"
    with pytest.raises(ValueError, match="context_path"):
        ModelConfig(context_encoder="hf")


def test_vlm_cached_features_give_the_same_loss(vlm_model):
    cfg = vlm_model.config
    ctx, frames, _ = make_inputs(cfg, batch=3)
    batch = {
        "images": ctx.images,
        "proprio": ctx.proprio,
        "instruction": ctx.instruction,
        "tactile": frames,
        "actions": torch.randn(3, cfg.horizon, cfg.action_dim),
    }
    live, _ = vlm_model.compute_loss(batch, torch.Generator().manual_seed(0))
    features = vlm_model.context_encoder.features(ctx.images, ctx.instruction)
    cached, _ = vlm_model.compute_loss(
        {**batch, "context_features": features}, torch.Generator().manual_seed(0)
    )
    torch.testing.assert_close(live, cached)


def test_vlm_backbone_is_frozen_and_outside_the_parameters(vlm_model):
    encoder = vlm_model.context_encoder
    names = {n for n, _ in vlm_model.named_parameters()}
    assert not any("backbone" in n for n in names) and encoder.backbone_parameters() > 0
    assert not any(p.requires_grad for p in encoder.backbone.parameters())
    vlm_model.train()
    assert not encoder.backbone.training  # dropout etc. stay off in a frozen backbone
    vlm_model.eval()


def test_vlm_autocast_is_bf16_on_cuda_only():
    from tacforcing.server.model.hf_context import autocast_settings

    assert autocast_settings(torch.device("cuda", 0)) == ("cuda", torch.bfloat16, True)
    assert autocast_settings(torch.device("cpu"))[2] is False


def test_vlm_model_moves_and_casts_the_backbone(tiny_vlm):
    model = make_model(vlm_config(tiny_vlm))
    backbone = model.context_encoder.backbone
    model.to(torch.float64)  # the same path as .to("cuda"): _apply reaches the backbone
    assert next(backbone.parameters()).dtype == torch.float64
    model.to(torch.float32)
    reference = model.context_encoder.features(*_images_text(model.config))
    backbone.to(torch.bfloat16)  # a half-precision backbone: the prefix the expert sees stays float32
    half = model.context_encoder.features(*_images_text(model.config))
    assert half.dtype == torch.float32
    torch.testing.assert_close(half, reference, rtol=0.1, atol=0.1)


def _images_text(cfg) -> tuple[torch.Tensor, torch.Tensor]:
    ctx, _, _ = make_inputs(cfg, batch=1)
    return ctx.images, ctx.instruction


def test_vlm_lora_adapters_start_as_the_base_train_and_round_trip(tiny_vlm, tmp_path):
    base = make_model(vlm_config(tiny_vlm))
    tuned = make_model(vlm_config(tiny_vlm, context_lora_rank=2))
    images, text = _images_text(tuned.config)
    adapters = [k for k in tuned.state_dict() if k.startswith("context_encoder.lora.")]
    assert adapters and all("q_proj" in k or "v_proj" in k for k in adapters)
    with torch.no_grad():  # up-projections start at zero: the same backbone output as without LoRA
        torch.testing.assert_close(
            tuned.context_encoder.features(images, text), base.context_encoder.features(images, text)
        )

    ctx, frames, noise = make_inputs(tuned.config, batch=2)
    batch = {"images": ctx.images, "proprio": ctx.proprio, "instruction": ctx.instruction, "tactile": frames}
    batch["actions"] = torch.randn(2, tuned.config.horizon, tuned.config.action_dim)
    optim = torch.optim.SGD(tuned.parameters(), lr=0.5)
    tuned.train()
    tuned.compute_loss(batch, torch.Generator().manual_seed(0))[0].backward()
    optim.step()
    tuned.eval()
    up = [v for k, v in tuned.state_dict().items() if k.endswith(".up")]
    assert any(bool(v.abs().sum() > 0) for v in up)  # gradients reached the adapters through the backbone

    folder = save_checkpoint(tmp_path / "lora", tuned, NormStats.identity(3, 4))
    loaded, _, _ = load_checkpoint(folder)
    torch.testing.assert_close(
        stream_chunk(loaded, ctx, frames, noise), stream_chunk(tuned, ctx, frames, noise)
    )
    torch.testing.assert_close(
        stream_chunk(tuned, ctx, frames, noise), tuned.sample_reference(ctx, frames, noise)
    )


def test_vlm_extra_loads_only_for_the_hf_encoder():
    from tests.test_boundaries import modules_after

    loaded = modules_after(
        "from tacforcing.server.model import TacForcingModel, tiny_config\nTacForcingModel(tiny_config())"
    )
    assert "tacforcing.server.model.encoders" in loaded
    assert not [m for m in loaded if m.startswith(("transformers", "tacforcing.server.model.hf_"))]
