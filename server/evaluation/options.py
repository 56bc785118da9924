"""``tacforcing eval`` and ``tacforcing demo`` options, written once (the command lines are derived
from them). Light: no torch or simulator import here."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tacforcing.client.transports import DEFAULT_TRANSPORT
from tacforcing.server.evaluation.transports import EVAL_TRANSPORTS, INPROC
from tacforcing.server.fields import device_field, json_field, torch_threads_field
from tacforcing.sim.commands import ALL_TASKS
from tacforcing.sim.workers import workers_field

# Evaluation seeds start here, far from the demonstration seeds (0 … episodes−1).
EVAL_SEED0 = 100_000
NO_RECORDING = "none"


def task_field() -> Any:
    """``--task``: one simulator task or all of them."""
    return field(default=ALL_TASKS, metadata={"help": f"a task name (lift_can, …) or {ALL_TASKS}"})


@dataclass(frozen=True)
class EvalOptions:
    checkpoint: str = field(metadata={"help": "checkpoint folder (model.safetensors, config.json, …)"})
    task: str = task_field()
    episodes: int = field(default=50, metadata={"min": 1, "help": "episodes per task"})
    transport: str = field(
        default=INPROC,
        metadata={"choices": EVAL_TRANSPORTS, "help": f"{INPROC} = the core in-process, no wire"},
    )
    seed0: int = field(
        default=EVAL_SEED0, metadata={"help": "first evaluation seed (disjoint from the demonstrations')"}
    )
    steps_per_block: int | None = field(
        default=None,
        metadata={
            "min": 1,
            "help": "sample with S steps per block instead of the checkpoint's (training does not fix S)",
        },
    )
    noise_scale: float | None = field(
        default=None,
        metadata={"help": "sample with this initial-noise scale instead of the checkpoint's (1 = trained)"},
    )
    continuity_actions: int | None = field(
        default=None,
        metadata={
            "help": "pull a chunk's first C actions toward the last commanded action instead of the "
            "checkpoint's C (0 = off)"
        },
    )
    json: str | None = json_field("write per-episode results and the summary here")
    card: bool = field(
        default=False,
        metadata={"help": "add the summary to the checkpoint's eval.json and model card (README.md)"},
    )
    device: str = device_field()
    workers: int = workers_field("episodes in this many processes (the same results as one)")
    # One thread per process by default: results replay bit for bit only at one thread count.
    torch_threads: int = torch_threads_field(1)


@dataclass(frozen=True)
class DemoOptions:
    checkpoint: str | None = field(
        default=None, metadata={"help": "checkpoint folder (default: the one shipped in the package)"}
    )
    task: str = task_field()
    # 20 episodes in about two minutes on a CPU: an interval of about ±20 points, said beside it
    episodes: int = field(default=5, metadata={"min": 1, "help": "episodes per task"})
    transport: str = field(default=DEFAULT_TRANSPORT, metadata={"choices": EVAL_TRANSPORTS})
    rerun: str = field(default="tacforcing_demo.rrd", metadata={"help": f"recording file, or {NO_RECORDING}"})
    device: str = device_field()
