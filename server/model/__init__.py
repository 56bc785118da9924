"""The TacForcing model (torch). Import from here; nothing here imports serving or training.

Names load lazily (PEP 562), so light modules such as ``config`` can be imported — e.g. by the CLI's
argument parsers — without pulling torch in.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "load_checkpoint": "checkpoint",
    "model_id": "checkpoint",
    "save_checkpoint": "checkpoint",
    "MODES": "config",
    "ModelConfig": "config",
    "tiny_config": "config",
    "instruction_limit": "config",
    "NormStats": "normalization",
    "TacForcingPolicy": "policy",
    "fake_observation": "policy",
    "random_policy": "policy",
    "StreamState": "state",
    "ContextInputs": "tacforcing",
    "TacForcingModel": "tacforcing",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value
