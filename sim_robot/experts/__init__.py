"""Scripted experts, one per task, each registered with `@register_expert`; `make_expert(task, env)`."""

from __future__ import annotations

from typing import Any

from tacforcing.sim.experts.base import Expert


def make_expert(task: str, env: Any, reactive: bool = True, plan: dict[str, float] | None = None) -> Expert:
    from tacforcing.sim.registry import expert_class

    return expert_class(task)(getattr(env, "unwrapped", env), reactive=reactive, plan=plan)


__all__ = ["Expert", "make_expert"]
