"""Options of `tacforcing bench serve` (the command line is derived from them)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from tacforcing.server.serving.commands import MODEL_SIZES


@dataclass(frozen=True)
class ServeBenchOptions:
    json: Path | None = field(default=None, metadata={"help": "write the figures here"})
    size: str = field(
        default="default", metadata={"choices": MODEL_SIZES, "help": "model size of the served policy"}
    )
    rounds: int = field(default=400, metadata={"help": "round trips per path and floor"})
    idle_levels: str = field(
        default="1,8,32", metadata={"help": "idle sessions open beside the measured one"}
    )
    budget_ms: float = field(default=50.0, metadata={"help": "p99 next-block budget for capacity"})
    level_seconds: float = field(default=3.0, metadata={"help": "run time of each sustained-load level"})
    max_level: int = field(default=64, metadata={"help": "largest number of sessions tried"})
    repeats: int = field(default=3, metadata={"help": "runs of each capacity level (the median is reported)"})
    stall_robots: int = field(default=16, metadata={"help": "robots of the stall-budget run (0 = skip it)"})
    quick: bool = field(default=False, metadata={"help": "tiny model, few rounds, short levels (tests)"})

    def effective(self) -> ServeBenchOptions:
        """The options a run uses: ``quick`` shrinks everything but the set of figures."""
        if not self.quick:
            return self
        return dataclasses.replace(
            self,
            size="tiny",
            rounds=min(self.rounds, 30),
            level_seconds=min(self.level_seconds, 0.3),
            max_level=min(self.max_level, 2),
        )

    @property
    def idle(self) -> tuple[int, ...]:
        return tuple(int(x) for x in self.idle_levels.split(",") if x.strip())
