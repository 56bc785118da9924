"""Which pretrained backbone folders the ``hf`` context encoder takes (light: json only, no torch).

Supported: ``model_type`` "idefics3" (the tests build a tiny random Idefics3 the way real weights are
saved, ``server/model/hf_tiny.py``; SmolVLM-256M/500M-Instruct folders carry this type). Others are
refused in one line before anything loads: SmolVLM2 ("smolvlm") needs torchvision for its video
processor, and no torchvision build loads beside this project's CPU torch; other families
(PaliGemma, Qwen2-VL, …) are untested here.
"""

from __future__ import annotations

import json
from pathlib import Path

from tacforcing.client.errors import UsageError, missing_path

SUPPORTED = ("idefics3",)


def check_backbone_folder(path: str | Path) -> Path:
    """``path`` when it is a local folder of a supported family, else a one-line UsageError."""
    folder = Path(path).expanduser()
    if not folder.is_dir():
        raise missing_path("VLM folder", folder)
    config = folder / "config.json"
    if not config.is_file():
        raise UsageError(f"VLM folder {str(folder)!r} has no config.json: not a save_pretrained folder")
    kind = json.loads(config.read_text()).get("model_type")
    if kind not in SUPPORTED:
        raise UsageError(
            f"VLM folder {str(folder)!r} holds a {kind!r} model; the hf context encoder takes "
            f"model_type {', '.join(SUPPORTED)} (e.g. SmolVLM-256M/500M-Instruct)"
        )
    return folder
