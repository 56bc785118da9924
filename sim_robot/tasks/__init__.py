"""One module per task; `make_task(name)` builds a fresh task object."""

from __future__ import annotations

import importlib

from tacforcing.sim.tasks.base import Outcome, Task

_CLASSES = {
    "lift_can": "LiftCan",
    "insert_peg": "InsertPeg",
    "wipe_board": "WipeBoard",
    "lift_bar": "LiftBar",
}


def make_task(name: str) -> Task:
    if name not in _CLASSES:
        raise ValueError(f"unknown task {name!r}; choose one of {sorted(_CLASSES)}")
    module = importlib.import_module(f"tacforcing.sim.tasks.{name}")
    return getattr(module, _CLASSES[name])()


__all__ = ["Outcome", "Task", "make_task"]
