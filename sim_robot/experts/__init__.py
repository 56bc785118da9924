"""Scripted experts, one per task; `make_expert(task, env, reactive)`."""

from __future__ import annotations

import importlib
from typing import Any

from tacforcing.sim.experts.base import Expert

_CLASSES = {
    "lift_can": ("pinch_lift", "LiftCanExpert"),
    "lift_bar": ("pinch_lift", "LiftBarExpert"),
    "insert_peg": ("insert_peg", "InsertPegExpert"),
    "wipe_board": ("wipe_board", "WipeBoardExpert"),
}


def make_expert(task: str, env: Any, reactive: bool = True) -> Expert:
    if task not in _CLASSES:
        raise ValueError(f"no expert for task {task!r}")
    module, cls = _CLASSES[task]
    expert_cls = getattr(importlib.import_module(f"tacforcing.sim.experts.{module}"), cls)
    return expert_cls(getattr(env, "unwrapped", env), reactive=reactive)


__all__ = ["Expert", "make_expert"]
