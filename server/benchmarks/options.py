"""Options of ``tacforcing bench model|train|serve``, written once (the command lines are derived
from them). Light: no torch here; defaults shared with other commands are imported, not restated."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from tacforcing.client.options import default_of
from tacforcing.server.fields import device_field, json_field, torch_threads_field
from tacforcing.server.model.config import MODES, ModelConfig
from tacforcing.server.serving.options import MODEL_SIZES, AppOptions
from tacforcing.server.training.options import PRESET_NAMES, TrainOptions

# p99 round-trip budgets (ms) the capacity figures are reported under: one and two 30 Hz control
# ticks, and round numbers either side.
CAPACITY_BUDGETS_MS = (33.3, 50.0, 66.7, 100.0)


@dataclass(frozen=True)
class BenchModelOptions:
    json: str | None = json_field()
    device: str = device_field()
    mode: str = field(default=default_of(ModelConfig, "mode"), metadata={"choices": sorted(MODES)})
    repeats: int = field(
        default=45, metadata={"min": 1, "help": "timed repeats per figure (the median is kept)"}
    )
    vlm: str | None = field(
        default=None,
        metadata={
            "help": "also bench the hf context encoder on this local VLM folder, side by side "
            "('tiny': a tiny random Idefics3 written to a temporary folder)"
        },
    )
    # One thread, as the server runs a lone session's push; --torch-threads N to see more.
    torch_threads: int = torch_threads_field(1)
    quiet_only: bool = field(
        default=False,
        metadata={"help": "skip the per-block figures beside a numpy matrix-product process"},
    )


@dataclass(frozen=True)
class BenchTrainOptions:
    json: str | None = json_field()
    steps: int = field(default=30, metadata={"min": 1, "help": "timed optimiser steps"})
    batch_size: int = field(default=default_of(TrainOptions, "batch_size"), metadata={"min": 1})
    image_size: int = field(
        default=32, metadata={"min": 1, "help": "camera size of the random demonstrations"}
    )
    preset: str = field(default=default_of(TrainOptions, "preset"), metadata={"choices": PRESET_NAMES})
    checkpoint: str | None = field(
        default=None, metadata={"help": "for the evaluation figure (default: the shipped one)"}
    )
    eval_episodes: int = field(default=2, metadata={"help": "evaluation episodes per task"})


@dataclass(frozen=True)
class BenchServeOptions:
    json: Path | None = json_field("write the figures here")
    device: str = device_field()  # the real model's servers; the no-op paths do no model work
    size: str = field(
        default=MODEL_SIZES[-1], metadata={"choices": MODEL_SIZES, "help": "model size of the served policy"}
    )
    rounds: int = field(default=200, metadata={"min": 1, "help": "round trips per path and floor, each time"})
    interleave: int = field(
        default=9,
        metadata={
            "min": 1,
            "help": "rounds in which every floor and no-op path runs in turn (medians reported; a "
            "ratio to a floor is the median of the rounds' own ratios)",
        },
    )
    idle_levels: str = field(
        default="1,8,32", metadata={"help": "idle sessions open beside the measured one"}
    )
    budget_ms: float = field(
        default=50.0,
        metadata={
            "above": 0,
            "help": "p99 round-trip budget of `capacity_ratio`; capacities under "
            f"{', '.join(f'{b:g}' for b in CAPACITY_BUDGETS_MS)} ms are reported too "
            "(66.7 = two 30 Hz ticks, the round trip within which the control loop's stall stays under one tick)",
        },
    )
    level_seconds: float = field(
        default=5.0, metadata={"above": 0, "help": "run time of each sustained-load level"}
    )
    level_samples: int = field(
        default=100,
        metadata={
            "min": 1,
            "help": "replies each run of a level collects at least (small levels run longer than "
            "--level-seconds): a p99 of fewer is little more than their largest",
        },
    )
    max_level: int = field(default=64, metadata={"min": 1, "help": "largest number of sessions tried"})
    repeats: int = field(
        default=3,
        metadata={
            "min": 1,
            "help": "passes over the capacity levels (a level's p99: the median over passes) and "
            "runs of the stall fleet (medians reported)",
        },
    )
    server_threads: int = field(
        default=0,
        metadata={
            "help": "torch threads of the real model's servers, batching on and off (0 = one per core, "
            "as `serve`); the extra stall replicas get one each"
        },
    )
    parallel_from: int = field(
        default=AppOptions.parallel_from,
        metadata={"help": "those servers' --parallel-from: calls over fewer sessions run on one thread"},
    )
    stall_robots: int = field(default=16, metadata={"help": "robots of the stall-budget run (0 = skip it)"})
    stall_replicas: int = field(
        default=2,
        metadata={
            "help": "also run the stall fleet against this many server processes of the same model, "
            "robot i on replica i mod N (one per core on a CPU box; 0 or 1 = skip)"
        },
    )
    stall_seconds: float = field(
        default=10.0,
        metadata={"above": 0, "help": "run time of each stall-budget run (the robots' episode length)"},
    )
    rerun_cost: bool = field(
        default=True,
        metadata={
            "help": "also time our paths (no-op model) with the server's Rerun recording saving to a "
            "temporary file (skipped without the viz extra)"
        },
    )
    quick: bool = field(default=False, metadata={"help": "tiny model, few rounds, short levels (tests)"})

    @property
    def idle(self) -> tuple[int, ...]:
        return tuple(int(x) for x in self.idle_levels.split(",") if x.strip())

    def effective(self) -> BenchServeOptions:
        """The options a run uses: ``quick`` shrinks everything but the set of figures."""
        if not self.quick:
            return self
        return dataclasses.replace(
            self,
            size="tiny",
            rounds=min(self.rounds, 30),
            interleave=min(self.interleave, 2),
            level_seconds=min(self.level_seconds, 0.3),
            level_samples=0,
            stall_seconds=min(self.stall_seconds, 1.0),
            max_level=min(self.max_level, 2),
        )
