"""The task registry: each task module registers its class with `@register_task`, each expert module its
expert with `@register_expert`; both packages are discovered, so adding a task touches only its scene,
task and expert files. Import-light: task and expert modules import numpy, never MuJoCo.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any, TypeVar

T = TypeVar("T")
_TASKS: dict[str, type] = {}
_EXPERTS: dict[str, type] = {}


def register_task(cls: type[T]) -> type[T]:
    """Class decorator for a `Task` subclass, registered under its own `name`; the scene file is
    `assets/scene_<cls.scene>.xml` (the name, unless the task says otherwise)."""
    name = getattr(cls, "name", "")
    if not name:
        raise ValueError(f'{cls.__name__} has no task name: give it `name: str = "..."`')
    if name in _TASKS and _TASKS[name] is not cls:
        raise ValueError(f"task {name!r} registered twice")
    _TASKS[name] = cls
    return cls


def register_expert(name: str):  # noqa: ANN201 - a class decorator
    """Class decorator for the scripted `Expert` of task `name`."""

    def add(cls: type[T]) -> type[T]:
        _EXPERTS[name] = cls
        return cls

    return add


def _discover(package: str) -> None:
    pkg = importlib.import_module(package)
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name != "base":
            importlib.import_module(f"{package}.{info.name}")


def task_classes() -> dict[str, type]:
    _discover("tacforcing.sim.tasks")
    return dict(sorted(_TASKS.items()))


def expert_class(task: str) -> type:
    _discover("tacforcing.sim.experts")
    if task not in _EXPERTS:
        raise ValueError(f"no expert for task {task!r}; tasks with experts: {sorted(_EXPERTS)}")
    return _EXPERTS[task]


def gym_id(task: str) -> str:
    return "tacforcing/" + "".join(p.title() for p in task.split("_")) + "-v0"


TASKS: tuple[str, ...] = tuple(task_classes())
GYM_IDS: dict[str, str] = {t: gym_id(t) for t in TASKS}


def make_task(name: str) -> Any:
    """A fresh task object for `name` (one of TASKS)."""
    return task_classes()[check_task(name)]()


def check_task(name: str, allow: str | None = None) -> str:
    """``name`` when it is a task (or ``allow``, e.g. "all"); else a :class:`UsageError` that names the
    closest task (``lift-can`` → ``lift_can``)."""
    from tacforcing.client.errors import unknown_name

    if name in task_classes() or (allow is not None and name == allow):
        return name
    raise unknown_name("task", name, task_classes(), extra=allow or "")


GYM_MODULE = "tacforcing.sim"  # gymnasium >= 1.0: gym.make(f"{GYM_MODULE}:{gym id}") imports it first


def register_gym_ids() -> None:
    """Register every task with gymnasium (idempotent); `gymnasium.make(id)` then builds our env.

    Also the ``gymnasium.envs`` entry point (pyproject.toml): gymnasium 0.26–0.29 call it on import,
    so no import of ours is needed there. Gymnasium 1.0 dropped that plugin loader; there the id
    with its module, ``gym.make("tacforcing.sim:tacforcing/LiftCan-v0")``, imports us first."""
    try:
        import gymnasium
    except ModuleNotFoundError:  # the sim extra is not installed: nothing to register
        return
    classes = task_classes()
    for task, gid in GYM_IDS.items():
        if gid not in gymnasium.registry:
            gymnasium.register(
                gid,
                entry_point="tacforcing.sim.env:TacForcingEnv",
                kwargs={"task": task},
                max_episode_steps=classes[task].max_steps,
            )
