"""``tacforcing run``'s options, written once: the command line is derived from them
(:func:`tacforcing.client.options.add_options`). Light: no transport or simulator import here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tacforcing.client.loop import LoopOptions
from tacforcing.client.policy_client import ClientOptions
from tacforcing.client.transports import DEFAULT_TRANSPORT, TRANSPORTS


@dataclass(frozen=True)
class RunOptions:
    task: str = field(metadata={"help": "simulator task, e.g. lift_can"})
    server: str = field(metadata={"help": "HOST:PORT of the server's gRPC or ZeroMQ endpoint"})
    transport: str = field(default=DEFAULT_TRANSPORT, metadata={"choices": sorted(TRANSPORTS)})
    episodes: int = field(default=1, metadata={"min": 1})
    seed: int = field(default=0, metadata={"help": "episode i resets the simulator with seed+i"})
    image_size: int | None = field(
        default=None,
        metadata={"min": 1, "help": "camera size (default: what the server's model declares); must match it"},
    )
    max_steps: int | None = field(
        default=LoopOptions.max_steps, metadata={"min": 1, "help": "cap on control ticks per episode"}
    )
    realtime: bool = field(
        default=LoopOptions.realtime, metadata={"help": "pace the loop at the robot's control rate"}
    )
    rt_priority: int = field(
        default=LoopOptions.rt_priority,
        metadata={
            "max": 99,
            "help": "with --realtime: run the loop's thread under SCHED_FIFO at this priority "
            "(1-99, needs CAP_SYS_NICE; 0 = normal scheduling)",
        },
    )
    timeout: float = field(
        default=ClientOptions.timeout_s,
        metadata={"above": 0, "help": "deadline of one request attempt, seconds"},
    )
    budget: float = field(
        default=ClientOptions.budget_s, metadata={"above": 0, "help": "all retries of one request, seconds"}
    )
    jpeg: bool = field(default=False, metadata={"help": "send camera frames as JPEG (needs OpenCV)"})
    json: Path | None = field(default=None, metadata={"help": "also write the summary here"})
    log_level: str = "WARNING"


@dataclass(frozen=True)
class VizOptions:
    """Where a session is shown in Rerun: at most one of the three (a mutually exclusive group)."""

    rerun: str | None = field(
        default=None, metadata={"metavar": "FILE.rrd", "help": "record the session to a Rerun file"}
    )
    rerun_connect: str | None = field(
        default=None,
        metadata={
            "metavar": "URL",
            "help": "stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy",
        },
    )
    rerun_serve: int | None = field(
        default=None,
        metadata={"metavar": "PORT", "max": 65535, "help": "serve the session on 127.0.0.1:PORT"},
    )

    @property
    def wanted(self) -> bool:
        return bool(self.rerun or self.rerun_connect or self.rerun_serve is not None)
