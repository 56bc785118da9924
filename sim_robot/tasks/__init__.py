"""One module per task, each registered with `@register_task` (found by `tacforcing.sim.registry`)."""

from __future__ import annotations

from tacforcing.sim.tasks.base import Outcome, Task

__all__ = ["Outcome", "Task"]
