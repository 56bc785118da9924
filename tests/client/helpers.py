"""Test doubles: a robot wrapper that records every tick, a transport wrapper that misbehaves."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from tacforcing.client.api import Block, PolicyError, PolicyTransport


class RecordingRobot:
    """Wraps a robot; ``ticks`` lists ("apply"|"hold", target) per tick; hooks run after a tick."""

    def __init__(
        self,
        robot,
        on_apply: Callable[[int], None] | None = None,
        on_hold: Callable[[int], None] | None = None,
    ) -> None:
        self.robot, self.spec = robot, robot.spec
        self.ticks: list[tuple[str, np.ndarray]] = []
        self.times: list[float] = []  # time.monotonic() of each command, the client's own clock
        self.on_apply, self.on_hold = on_apply, on_hold
        self.holds = 0

    def observe(self):
        return self.robot.observe()

    def read_tactile(self):
        return self.robot.read_tactile()

    def status(self):
        return self.robot.status()

    def last_target(self):
        return self.robot.last_target()

    def apply(self, action):
        assert np.isfinite(action).all()
        self.robot.apply(action)
        self.ticks.append(("apply", np.array(action)))
        self.times.append(time.monotonic())
        if self.on_apply:
            self.on_apply(len(self.ticks))

    def hold(self):
        self.ticks.append(("hold", self.robot.last_target()))
        self.times.append(time.monotonic())
        self.robot.hold()
        self.holds += 1
        if self.on_hold:
            self.on_hold(self.holds)

    def kinds(self) -> str:
        return "".join("a" if k == "apply" else "H" for k, _ in self.ticks)


class MeddlingTransport:
    """Delegates to a real transport; ``meddle(n, block)`` may change the n-th block (1-based) or raise."""

    def __init__(self, inner: PolicyTransport, meddle: Callable[[int, Block], Block]) -> None:
        self.inner, self.meddle, self.blocks = inner, meddle, 0

    def server_info(self, timeout_s):
        return self.inner.server_info(timeout_s)

    def start_chunk(self, request, timeout_s):
        return self._seen(self.inner.start_chunk(request, timeout_s))

    def push_tactile(self, session_id, sequence, chunk_id, tactile, timeout_s):
        return self._seen(self.inner.push_tactile(session_id, sequence, chunk_id, tactile, timeout_s))

    def end_session(self, session_id, timeout_s):
        return self.inner.end_session(session_id, timeout_s)

    def close(self):
        self.inner.close()

    def _seen(self, block: Block) -> Block:
        self.blocks += 1
        return self.meddle(self.blocks, block)


def with_actions(block: Block, fn: Callable[[np.ndarray], None]) -> Block:
    actions = np.array(block.actions)
    fn(actions)
    return replace(block, actions=actions)


def lost_reply(block: Block) -> Block:
    raise PolicyError("UNAVAILABLE", "reply lost (test)")
