"""Scripted experts, one per task, each registered with `@register_expert`; `make_expert(task, env)`."""

from __future__ import annotations

from typing import Any

from tacforcing.sim.experts.base import Expert
from tacforcing.sim.spec import BLOCK


def make_expert(
    task: str,
    env: Any,
    reactive: bool = True,
    plan: dict[str, float] | None = None,
    touch_period: int | None = BLOCK,
) -> Expert:
    from tacforcing.sim.registry import expert_class

    cls = expert_class(task)
    return cls(getattr(env, "unwrapped", env), reactive=reactive, plan=plan, touch_period=touch_period)


__all__ = ["Expert", "make_expert"]
