"""A fleet of synthetic robots, each driven by the real control loop: the loop's own stall.

Every robot runs :class:`~tacforcing.client.loop.ControlLoop` with ``realtime=True`` against the
benchmark's server, with its own :class:`~tacforcing.client.policy_client.PolicyClient`, so the
figures are what ``tacforcing run --realtime`` would record, not a benchmark's own timing.

What the stall is. In realtime mode each command waits for its tick on a fixed grid at the robot's
rate (30 Hz). The push of block k's touch leaves right after block k's last command, and block k+1
is *due* at the next tick, one control period later. The stall (``EpisodeStats.stall_s``) is the
time from that due tick until the block could be played: zero when the reply came in time, and
from the first tick missed the robot holds its last target until it arrives. The round trip
(``rtt_s``, request sent to reply decoded) is a different figure: the reply has a whole tick to come
back before it is late, so stall ≈ max(0, round trip − one tick) plus the loop's own delays. A fleet
whose round trips are all under 33 ms never stalls; the round-trip p99 of
:mod:`~tacforcing.server.benchmarks.serving.sustained` is not a stall.

The robots have no physics: a fixed observation and touch, and ``apply``/``hold`` only record the
target. All loops run as threads of this one process (one GIL, the same two cores as the server),
which a real fleet, one computer per robot, does not share: ``client_cpu_cores`` reports what they
cost here.
"""

from __future__ import annotations

import gc
import resource
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from tacforcing.client.api import ServerInfo
from tacforcing.client.connection import connect
from tacforcing.client.loop import ControlLoop, LoopOptions
from tacforcing.client.policy_client import PolicyClient
from tacforcing.client.robots.base import Observation, RobotSpec, RobotStatus
from tacforcing.client.stats import EpisodeStats

CONTROL_TICK_MS = 1000 / 30
STALL_DEFINITION = (
    "loop stall: time from when a block was due (the tick after the previous block's last command) "
    "until it could be played; ControlLoop(realtime=True), 30 Hz"
)
# A random-weight model's actions are unnormalised noise of order one to ten, and consecutive ones
# jump by as much: real joint limits would have the safety check reject most blocks (and a rejected
# block is a fault, not a stall). Limits this wide let every finite block through.
WIDE_LIMIT = 1e6


def robot_spec(info: ServerInfo) -> RobotSpec:
    """A spec that fits the served model (cameras, shapes, rate) with limits that never reject."""
    d = info.action_dim
    return RobotSpec(
        cameras={name: tuple(shape) for name, shape in info.cameras.items()},  # type: ignore[misc]
        proprio_shape=tuple(info.proprio_shape),
        tactile_shape=tuple(info.tactile_shape),
        action_dim=d,
        control_hz=info.control_hz,
        action_low=np.full(d, -WIDE_LIMIT, np.float32),
        action_high=np.full(d, WIDE_LIMIT, np.float32),
        max_step=np.full(d, WIDE_LIMIT, np.float32),
    )


@dataclass
class SyntheticRobot:
    """A :class:`~tacforcing.client.robots.base.Robot` without physics: it observes the same frame
    every time and only remembers the last target (O(1) per tick); never done."""

    spec: RobotSpec
    observation: Observation
    tactile: np.ndarray
    target: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.target = np.zeros(self.spec.action_dim, np.float32)

    def observe(self) -> Observation:
        return self.observation

    def read_tactile(self) -> np.ndarray:
        return self.tactile

    def apply(self, action: np.ndarray) -> None:
        self.target = action

    def hold(self) -> None:  # the target stays what it was
        pass

    def status(self) -> RobotStatus:  # LoopOptions.max_steps ends the episode
        return RobotStatus()

    def last_target(self) -> np.ndarray:
        return self.target


def fake_inputs(info: ServerInfo) -> tuple[Observation, np.ndarray]:
    """A fixed observation and touch of the served shapes (when the caller has none)."""
    rng = np.random.default_rng(0)
    images = {
        name: rng.integers(0, 256, tuple(shape), dtype=np.uint8) for name, shape in info.cameras.items()
    }
    proprio = np.zeros(info.proprio_shape, np.float32)
    tactile = (rng.random(tuple(info.tactile_shape)) * 1e-3).astype(np.float32)
    return Observation(images, proprio, "lift the can"), tactile


def as_observation(obs: dict) -> Observation:
    """The benchmark's observation map (``images``, ``proprio``, ``instruction``) as a robot's."""
    return Observation(obs["images"], obs["proprio"], obs["instruction"])


def _robot_thread(
    client: PolicyClient,
    robot: SyntheticRobot,
    options: LoopOptions,
    delay_s: float,
    gate: threading.Barrier,
    out: list[EpisodeStats],
    errors: list[str],
) -> None:
    try:
        client.check(robot.spec)  # a real round trip: ZeroMQ connects lazily
        gate.wait(timeout=60)  # every client connected before any loop starts
        time.sleep(delay_s)  # block boundaries spread over one block period, like a real fleet's
        out.append(ControlLoop(robot, client, options).run())
    except Exception as exc:  # noqa: BLE001 - counted, reported
        gate.abort()  # the others must not wait for this one at the gate
        errors.append(f"{type(exc).__name__}: {exc}")


def _server_info(address: str, transport: str) -> ServerInfo:
    probe = connect(address, transport)
    try:
        return probe.server_info()
    finally:
        probe.close()


def _run_loops(
    address: str | list[str],
    transport: str,
    robots: int,
    seconds: float,
    inputs: tuple[Observation, np.ndarray] | None,
) -> tuple[list[EpisodeStats], list[str], ServerInfo, float]:
    """Every robot's episode stats, the errors raised, the server info and the client CPU cores
    used. Several addresses: replicas of one server, robot i on replica i mod n."""
    replicas = [address] if isinstance(address, str) else list(address)
    info = _server_info(replicas[0], transport)
    spec = robot_spec(info)
    observation, tactile = inputs or fake_inputs(info)
    options = LoopOptions(max_steps=round(seconds * spec.control_hz), realtime=True)
    block_period = info.block_size / spec.control_hz
    clients = [connect(replicas[i % len(replicas)], transport) for i in range(robots)]
    gate, stats, errors = threading.Barrier(robots), [], []
    threads = [
        threading.Thread(
            target=_robot_thread,
            args=(
                c,
                SyntheticRobot(spec, observation, tactile),
                options,
                i * block_period / robots,
                gate,
                stats,
                errors,
            ),
            daemon=True,
        )
        for i, c in enumerate(clients)
    ]
    cpu0, wall0 = _cpu_s(), time.monotonic()
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=seconds + block_period + 60)
    finally:
        for c in clients:
            c.close()
    cores = (_cpu_s() - cpu0) / max(time.monotonic() - wall0, 1e-9)
    errors += ["robot thread did not finish"] * sum(t.is_alive() for t in threads)
    return stats, errors, info, cores


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _ms(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values) * 1e3, q)) if values else 0.0


def summarize(
    stats: list[EpisodeStats], errors: list[str], robots: int, seconds: float, info: ServerInfo
) -> dict:
    """Pooled over every robot's blocks: stall and round-trip percentiles, counts, the verdict."""
    stall = [s for e in stats for s in e.stall_s]
    rtt = [s for e in stats for s in e.rtt_s]
    server = [ms / 1e3 for e in stats for ms in e.server_ms]  # the reply's server time (no transport)
    faults = sum(sum(e.faults.values()) for e in stats)
    rejected = sum(sum(e.rejected.values()) for e in stats)
    aborted = sum(e.aborted is not None for e in stats)
    out = {
        "robots": robots,
        "seconds": seconds,
        "blocks": len(stall),
        "expected_blocks": int(robots * np.ceil(round(seconds * info.control_hz) / info.block_size)),
        "stall_p50_ms": _ms(stall, 50),
        "stall_p99_ms": _ms(stall, 99),
        "stall_max_ms": _ms(stall, 100),
        "rtt_p50_ms": _ms(rtt, 50),
        "rtt_p99_ms": _ms(rtt, 99),
        "server_p50_ms": _ms(server, 50),
        "server_p99_ms": _ms(server, 99),
        "late_blocks": sum(s > 0 for s in stall),
        "hold_ticks": sum(e.hold_ticks for e in stats),
        "max_command_gap_ms": max((e.max_gap_s for e in stats), default=0.0) * 1e3,
        "faults": faults,
        "rejected": rejected,
        "aborted": aborted,
        "retries": sum(e.retries for e in stats),
        "errors": errors,
    }
    out["clean"] = faults == rejected == aborted == 0 and not errors and len(stats) == robots and bool(stall)
    out["stall_within_tick"] = out["clean"] and out["stall_p99_ms"] < CONTROL_TICK_MS
    return out


def fleet_stall(
    address: str | list[str],
    transport: str,
    robots: int,
    seconds: float,
    inputs: tuple[Observation, np.ndarray] | None = None,
) -> dict:
    """``robots`` realtime control loops against the server at ``address`` for ``seconds`` each
    (``seconds`` × 30 ticks), started staggered over one block period; their pooled stall, round
    trips and faults. ``inputs``: the fixed observation and touch (default: of the served shapes)."""
    stats, errors, info, cores = _run_loops(address, transport, robots, seconds, inputs)
    # The loops ran with the collector off (their realtime sections): collect their garbage now,
    # not in the middle of whatever this process measures next (a full pass takes tens of ms).
    gc.collect()
    return {**summarize(stats, errors, robots, seconds, info), "client_cpu_cores": cores}


def repeated_fleet(
    address: str | list[str],
    transport: str,
    robots: int,
    seconds: float,
    repeats: int,
    inputs: tuple[Observation, np.ndarray] | None = None,
) -> dict:
    """``fleet_stall`` ``repeats`` times: the medians of the per-run percentiles (as
    the capacity levels of ``sustained``), the largest stall, the counts summed, and every run."""
    runs = [fleet_stall(address, transport, robots, seconds, inputs) for _ in range(max(1, repeats))]
    medians = ("stall_p50_ms", "stall_p99_ms", "rtt_p50_ms", "rtt_p99_ms", "server_p50_ms", "server_p99_ms")
    medians += ("client_cpu_cores",)
    sums = (
        "blocks",
        "expected_blocks",
        "late_blocks",
        "hold_ticks",
        "faults",
        "rejected",
        "aborted",
        "retries",
    )
    out = {
        "robots": robots,
        "seconds": seconds,
        "repeats": len(runs),
        **{k: float(np.median([r[k] for r in runs])) for k in medians},
        "stall_max_ms": max(r["stall_max_ms"] for r in runs),
        **{k: sum(r[k] for r in runs) for k in sums},
        "errors": [e for r in runs for e in r["errors"]],
        "clean": all(r["clean"] for r in runs),
        "runs": runs,
    }
    out["stall_within_tick"] = out["clean"] and out["stall_p99_ms"] < CONTROL_TICK_MS
    return out
