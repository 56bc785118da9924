"""The tiny random SmolVLM/Idefics3 folder the ``vlm`` tests load, as a user's weights would be."""

from __future__ import annotations

from pathlib import Path

import pytest

from tacforcing.server.model import ModelConfig, tiny_config

IMAGE = 32  # the backbone's input edge; camera frames of any size are resized by its processor


def write_tiny_vlm(folder: Path) -> Path:
    pytest.importorskip("transformers", reason="the vlm extra")
    from tacforcing.server.model.hf_tiny import write_tiny_idefics3

    return write_tiny_idefics3(folder, image_size=IMAGE)


def vlm_config(path: Path, **changes) -> ModelConfig:
    return tiny_config(context_encoder="hf", context_path=str(path), **changes)
