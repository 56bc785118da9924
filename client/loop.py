"""The control loop: start a chunk, play its blocks on the robot's clock, push touch between them.

One chunk = K blocks of B actions. After a block's last action the loop reads the touch felt during
that block and pushes it; the reply is the next block. The server needs that touch to plan the next
block, so this push cannot be sent earlier, and each block boundary costs at least one round trip
(the *stall*, measured per block). On a real robot, keep the round trip short (same LAN, a GPU
server, batching off) rather than pre-fetching: a pre-fetched block would not have felt the touch.

Whenever no safe block is available (missed deadline, dead server, a rejected block) the robot holds
its last commanded target at the very next tick, never extrapolating. The loop then reconnects with
backoff and starts a fresh chunk. ``realtime=True`` keeps a fixed tick grid at ``control_hz``: each
command waits for its tick, the push leaves right after a block's last command, and its reply is
due at the next tick; from the first tick it misses, the held target is sent on every tick (requests,
reconnects and handshakes run on a worker thread) until blocks flow again. ``realtime=False`` runs as
fast as the robot steps (for simulation: the simulated world waits while the request is out).
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from tacforcing.client.api import Block, Code, PolicyError, ServerInfo
from tacforcing.client.clock import SPIN_S, sleep_until
from tacforcing.client.policy_client import PolicyClient
from tacforcing.client.realtime import MAX_PRIORITY, collect_young, realtime_section, thread_usage
from tacforcing.client.robots.base import Robot, RobotSpec
from tacforcing.client.safety import SafetyLimits, check_block
from tacforcing.client.stats import EpisodeStats

log = logging.getLogger("tacforcing.client.loop")
T = TypeVar("T")
GC_SLACK_S = 0.01  # a young-generation collection fits many times in this much time before a tick
SERVER_GONE = "server did not come back"  # EpisodeStats.aborted when reconnecting gave up
# EpisodeStats.aborted when the episode's time ran out while reconnecting (the next one tries again)
ENDED_UNREACHABLE = "the episode ended while the server was unreachable"
FATAL = (Code.INCOMPATIBLE, Code.UNAUTHENTICATED, Code.INVALID_ARGUMENT)  # retrying cannot help
NO_RECONNECT = (Code.FAILED_PRECONDITION, Code.NOT_FOUND)  # the server is fine: just start a fresh chunk


@dataclass(frozen=True)
class LoopOptions:
    max_steps: int | None = None  # control ticks; None = until the robot reports done
    realtime: bool = False
    # realtime only: SCHED_FIFO priority of the loop's thread (1-99; 0 = normal scheduling), see
    # client/realtime.py (automatic garbage collection is off and the GIL switches faster either way)
    rt_priority: int = 0
    seed: int | None = None  # chunk c uses noise seed seed + c; None = the server draws
    max_faults: int = 10  # consecutive faults/rejections before the episode is aborted
    recover_timeout_s: float = 10.0  # give up reconnecting after this long
    reconnect_backoff_s: float = 0.05
    max_reconnect_backoff_s: float = 1.0
    end_session: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.rt_priority <= MAX_PRIORITY:
            raise ValueError(f"rt_priority must be in 0..{MAX_PRIORITY}, got {self.rt_priority}")


class LoopObserver(Protocol):
    """Hooks for visualisation/recording (see :class:`tacforcing.client.viz.SessionViz`)."""

    def on_start(self, info: ServerInfo | None, spec: RobotSpec) -> None: ...

    def on_tick(self, step: int, robot: Robot, action: np.ndarray, held: bool) -> None: ...

    def on_block(self, step: int, block: Block, stall_s: float) -> None: ...

    def on_event(self, step: int, kind: str, detail: str) -> None: ...


class ControlLoop:
    def __init__(
        self,
        robot: Robot,
        client: PolicyClient,
        options: LoopOptions | None = None,
        safety: SafetyLimits | None = None,
        observer: LoopObserver | None = None,
    ) -> None:
        self.robot, self.client = robot, client
        self.opt = options or LoopOptions()
        self.safety = safety or SafetyLimits.from_spec(robot.spec)
        self.observer = observer
        self.stats = EpisodeStats()
        self.period = 1.0 / robot.spec.control_hz
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="policy-rpc") if self.opt.realtime else None
        if self._pool is not None:  # its thread starts now, at normal priority, not inside the section
            self._pool.submit(lambda: None).result()
        self._tick_started, self._tick_usage = time.monotonic(), (0, 0)
        self._due = self._tick_started  # when the next command is due (realtime)
        self._consecutive = 0
        self._retries_before = client.retries

    # ---------------------------------------------------------------- episode
    def run(self) -> EpisodeStats:
        """Play one episode (the robot already reset). Raises PolicyError(INCOMPATIBLE) before moving."""
        section = realtime_section(self.opt.rt_priority) if self.opt.realtime else contextlib.nullcontext()
        with section:
            return self._run()

    def _run(self) -> EpisodeStats:
        started = time.monotonic()
        try:
            info = self.client.check(self.robot.spec)
        except PolicyError as exc:  # the server is down between episodes: hold and reconnect
            if exc.code in FATAL or not self._recover(exc.code):
                self._finish(started, end_session=False)
                if exc.code in FATAL:
                    raise
                return self.stats
            info = self.client.info
        if self.observer is not None:
            self.observer.on_start(info, self.robot.spec)
        try:
            self._episode()
        finally:
            self._finish(started)
        return self.stats

    def _episode(self) -> None:
        self._due = time.monotonic() + self.period  # the first command's tick
        need_start = True
        while not self._over():
            try:
                block, stall = self._fetch(need_start)
            except PolicyError as exc:
                need_start = True
                if not self._fault(exc.code, exc.message) or not self._recover(exc.code):
                    return
                continue
            block_size = self.client.info.block_size if self.client.info else len(block.actions)
            verdict = check_block(block.actions, self.robot.last_target(), self.safety, block_size)
            if not verdict.ok:
                self.stats.rejected[verdict.reason] += 1
                need_start = True
                if not self._fault("REJECTED", f"{verdict.reason}: {verdict.detail}", count=False):
                    return
                continue
            self._consecutive = 0
            self._record_block(block, stall)
            self._play(block)
            need_start = block.last_block

    def _over(self) -> bool:
        s = self.robot.status()
        return s.done or (self.opt.max_steps is not None and self.stats.steps >= self.opt.max_steps)

    # ---------------------------------------------------------------- requests
    def _fetch(self, start: bool) -> tuple[Block, float]:
        """The next block and the stall it cost; holds on every tick it is late (realtime)."""
        due = self._due if self._pool is not None else time.monotonic()
        call = self._start_call() if start else self._push_call()
        block = self._off_thread(call)
        return block, max(0.0, time.monotonic() - due)

    def _off_thread(self, call: Callable[[], T]) -> T:
        """``call()``; in realtime on the worker thread, holding on every tick it is late."""
        return call() if self._pool is None else self._wait_holding(self._pool.submit(call))

    def _start_call(self):  # noqa: ANN202 - a zero-argument callable returning a Block
        obs, tactile = self.robot.observe(), self.robot.read_tactile()
        seed = None if self.opt.seed is None else self.opt.seed + self.stats.chunks_started
        self.stats.chunks_started += 1
        # what the robot commands now (played or held); nothing yet at the episode's first tick
        held = self.robot.last_target() if self.stats.steps else None
        return lambda: self.client.start_chunk(obs, tactile, seed, held)

    def _push_call(self):  # noqa: ANN202
        tactile = self.robot.read_tactile()
        return lambda: self.client.push_tactile(tactile)

    def _wait_holding(self, future: Future[T]) -> T:
        # Due at the next tick; from the first tick missed, the held target goes out on every tick.
        if self._due - time.monotonic() > GC_SLACK_S:  # time to spare: the garbage, off the tick
            collect_young()
        while True:
            try:
                return future.result(timeout=max(0.0, self._due - SPIN_S - time.monotonic()))
            except FutureTimeout:
                if sleep_until(self._due, future.done):  # the reply came in the last stretch
                    continue
                if not self._hold():  # the episode is over: nothing to command, keep the grid
                    self._due += self.period

    # ---------------------------------------------------------------- robot
    def _play(self, block: Block) -> None:
        for action in block.actions:
            if self._over():
                return
            self._tick(np.asarray(action, np.float32), held=False)
        self.stats.blocks_played += 1

    def _hold(self) -> bool:
        if self._over():  # done, or max_steps commanded: no more ticks
            return False
        self._tick(self.robot.last_target(), held=True)
        return True

    def _tick(self, action: np.ndarray, held: bool) -> None:
        if self.opt.realtime:  # each command on its tick; a late tick is not made up by a burst
            sleep_until(self._due)
        now = time.monotonic()
        usage = thread_usage() if self.opt.realtime else (0, 0)
        if self.stats.steps:
            gap = now - self._tick_started
            if gap > self.stats.max_gap_s:
                self._record_gap(gap, usage)
            if self.opt.realtime and gap > 2 * self.period:  # in simulation the world waits
                log.warning(
                    "step %d: %.0f ms since the last command (the process was late)",
                    self.stats.steps,
                    gap * 1e3,
                )
        self._tick_started, self._tick_usage = now, usage
        # on the grid; after a long stall the grid restarts from this command
        nxt = self._due + self.period
        self._due = nxt if nxt > self._tick_started else self._tick_started + self.period
        if held:
            self.robot.hold()
            self.stats.hold_ticks += 1
        else:
            self.robot.apply(action)
            self.stats.actions_played += 1
        if self.observer is not None:
            self.observer.on_tick(self.stats.steps, self.robot, action, held)
        self.stats.steps += 1

    def _record_gap(self, gap: float, usage: tuple[int, int]) -> None:
        """The longest gap so far: when it ended, and what the loop's thread went through in it."""
        s = self.stats
        s.max_gap_s, s.max_gap_step = gap, s.steps
        s.max_gap_preemptions = usage[0] - self._tick_usage[0]
        s.max_gap_page_faults = usage[1] - self._tick_usage[1]

    # ---------------------------------------------------------------- faults
    def _fault(self, code: str, message: str, count: bool = True) -> bool:
        """Hold at once, log and count; False when the episode must stop."""
        self._hold()
        if count:
            self.stats.faults[code] += 1
        self._event("fault", f"{code}: {message}")
        log.warning("step %d: %s: %s -> holding", self.stats.steps, code, message)
        self._consecutive += 1
        if code in FATAL:
            self.stats.aborted = f"{code}: {message}"
        elif self._consecutive >= self.opt.max_faults:
            self.stats.aborted = f"{self._consecutive} consecutive faults, last {code}: {message}"
        return self.stats.aborted is None

    def _recover(self, code: str) -> bool:
        """Reconnect with backoff (holding meanwhile) until the server answers and still fits."""
        if code in NO_RECONNECT:
            return True
        began, pause = time.monotonic(), self.opt.reconnect_backoff_s
        give_up = began + self.opt.recover_timeout_s
        while time.monotonic() < give_up:
            if self._over():  # not given up: the episode is over, the run may go on
                self.stats.aborted = f"{ENDED_UNREACHABLE} ({time.monotonic() - began:.1f} s)"
                return False
            try:
                self.stats.reconnect_attempts += 1
                self._off_thread(self._reconnect)
                self.stats.reconnects += 1
                self._event("reconnected", self.client.info.model_id if self.client.info else "")
                return True
            except PolicyError as exc:
                if exc.code in FATAL:
                    self.stats.aborted = f"{exc.code}: {exc.message}"
                    return False
                self._sleep_holding(pause)
                pause = min(2 * pause, self.opt.max_reconnect_backoff_s)
        self.stats.aborted = self.stats.aborted or SERVER_GONE
        return False

    def _reconnect(self) -> None:
        self.client.reconnect()
        self.client.check(self.robot.spec)

    def _sleep_holding(self, seconds: float) -> None:
        """Wait ``seconds``; the robot holds on every tick (realtime) or once (simulation speed)."""
        if not self.opt.realtime:
            self._hold()
            time.sleep(seconds)
            return
        end = time.monotonic() + seconds
        while time.monotonic() < end and not self._over():
            self._hold()

    # ---------------------------------------------------------------- bookkeeping
    def _record_block(self, block: Block, stall: float) -> None:
        s = self.stats
        s.blocks_received += 1
        s.replayed_blocks += int(block.replayed)
        s.stall_s.append(stall)
        s.rtt_s.append(block.rtt_s)
        s.server_ms.append(block.timing.total_us / 1e3)
        if self.observer is not None:
            self.observer.on_block(s.steps, block, stall)

    def _event(self, kind: str, detail: str) -> None:
        if self.observer is not None:
            self.observer.on_event(self.stats.steps, kind, detail)

    def _finish(self, started: float, end_session: bool = True) -> None:
        s, status = self.stats, self.robot.status()
        s.done, s.success, s.failure = status.done, status.success, status.failure
        s.retries = self.client.retries - self._retries_before
        if self.opt.end_session and end_session:
            try:
                self.client.end_session()
            except PolicyError as exc:  # the server may be gone; its TTL frees the session
                log.info("end_session failed: %s", exc)
        if self._pool is not None:
            self._pool.shutdown(wait=False)
        s.wall_s = time.monotonic() - started


def run_episode(
    robot: Robot,
    client: PolicyClient,
    options: LoopOptions | None = None,
    safety: SafetyLimits | None = None,
    observer: LoopObserver | None = None,
) -> EpisodeStats:
    """One episode of ``robot`` driven by ``client``'s server; see :class:`ControlLoop`."""
    return ControlLoop(robot, client, options, safety, observer).run()
