"""`tacforcing train --context-encoder hf:PATH`: a frozen tiny VLM trains from a feature cache on disk
(computed once, reused) or live, and the checkpoint rebuilds from the base weights' path."""

from __future__ import annotations

import argparse
import json
import shutil

import pytest
from safetensors.torch import load_file

from tacforcing.server.commands import register_train
from tacforcing.server.model import load_checkpoint
from tacforcing.server.training.options import parse_context_encoder
from tacforcing.server.training.random_demos import write_random_demos
from tacforcing.server.training.trainer import Trainer, TrainOptions
from tests.vlm import IMAGE

pytest.importorskip("transformers")
pytest.importorskip("tacforcing.sim.dataset")


def _options(tmp_path, data, vlm, **kw) -> TrainOptions:
    base = dict(
        data=data,
        out=str(tmp_path / "run"),
        context_encoder=f"hf:{vlm}",
        steps=2,
        batch_size=4,
        warmup=1,
        val_every=2,
        num_blocks=4,
        block_size=5,
        steps_per_block=1,
        start_stride=5,
    )
    return TrainOptions(**{**base, **kw})


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return write_random_demos(tmp_path_factory.mktemp("demos"), episodes=2, length=20, image_size=IMAGE)


def test_vlm_train_from_feature_cache_then_resume_reuses_it(tmp_path, demos, tiny_vlm, capsys):
    cache = tmp_path / "features"
    Trainer(_options(tmp_path, demos, tiny_vlm, feature_cache=str(cache))).run()
    assert "2 of 2 episodes computed" in capsys.readouterr().out
    assert len(list(cache.glob("*.npy"))) == 2
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert log[-1]["step"] == 2 and log[-1]["val_loss"] > 0

    folder = tmp_path / "run" / "checkpoint"
    config = json.loads((folder / "config.json").read_text())
    assert config["context_encoder"] == "hf" and config["context_path"] == str(tiny_vlm.resolve())
    assert not any("backbone" in k for k in load_file(str(folder / "model.safetensors")))
    model, _, meta = load_checkpoint(folder)
    assert meta["step"] == 2 and model.config.context_name == "hf:tiny-idefics3"

    Trainer(_options(tmp_path, demos, tiny_vlm, feature_cache=str(cache), steps=3)).run()
    assert "0 of 2 episodes computed" in capsys.readouterr().out


def test_vlm_train_live_backbone_without_cache(tmp_path, demos, tiny_vlm):
    trainer = Trainer(_options(tmp_path, demos, tiny_vlm, steps=1, val_every=1))
    before = {k: v.clone() for k, v in trainer.model.state_dict().items()}
    trainer.run()
    changed = [k for k, v in trainer.model.state_dict().items() if not v.equal(before[k])]
    assert any(k.startswith("context_encoder.proj") for k in changed)  # the projection is fine-tuned


def test_vlm_bundled_backbone_serves_without_the_base_folder(tmp_path, demos, tiny_vlm):
    base = shutil.copytree(tiny_vlm, tmp_path / "base")
    Trainer(_options(tmp_path, demos, base, steps=1, val_every=1, bundle_backbone=True)).run()
    folder = tmp_path / "run" / "checkpoint"
    assert json.loads((folder / "config.json").read_text())["context_path"] == "backbone"
    shutil.rmtree(base)
    model, _, _ = load_checkpoint(folder)
    assert (
        model.config.context_path == str(folder / "backbone") and model.context_encoder.backbone_parameters()
    )


def test_vlm_feature_cache_needs_the_hf_encoder_without_lora(tmp_path, demos, tiny_vlm):
    with pytest.raises(ValueError, match="--feature-cache needs"):
        Trainer(_options(tmp_path, demos, tiny_vlm, context_encoder="scratch", feature_cache=str(tmp_path)))
    with pytest.raises(ValueError, match="train without --feature-cache"):
        Trainer(_options(tmp_path, demos, tiny_vlm, lora_rank=2, feature_cache=str(tmp_path)))


def test_vlm_train_lora_adapters(tmp_path, demos, tiny_vlm):
    Trainer(_options(tmp_path, demos, tiny_vlm, lora_rank=2, steps=1, val_every=1)).run()
    weights = load_file(str(tmp_path / "run" / "checkpoint" / "model.safetensors"))
    assert any(k.startswith("context_encoder.lora.") for k in weights)
    model, _, _ = load_checkpoint(tmp_path / "run" / "checkpoint")
    assert model.config.context_lora_rank == 2


def test_vlm_context_encoder_flag(tmp_path):
    (tmp_path / "config.json").write_text('{"model_type": "idefics3"}')
    parser = argparse.ArgumentParser()
    register_train(parser.add_subparsers())
    args = parser.parse_args(["train", "--data", "d", "--out", "o", "--context-encoder", f"hf:{tmp_path}"])
    assert args.context_encoder == f"hf:{tmp_path}"
    assert parse_context_encoder(args.context_encoder) == ("hf", str(tmp_path.resolve()))
    assert parse_context_encoder("scratch") == ("scratch", None)
    for bad in ("hf", "hf:", "clip:x", "scratch:x"):
        with pytest.raises(ValueError, match="hf:PATH"):
            parse_context_encoder(bad)
