"""Cross-session micro-batching: one model thread runs the pending steps of many sessions as one
``step_batch`` call (and pending chunk starts as one ``start_batch``).

The thread takes whatever is queued; while fewer jobs are collected than sessions that may push
(``busy_hint``) it waits at most ``max_wait_s`` for more. Under load the queue fills while the
model runs, so batches form without any waiting; a lone session never waits. ``max_batch=1`` is
plain serial serving (``--no-batching``) through the same thread, which keeps comparisons fair.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field

import numpy as np

from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Timing
from tacforcing.server.model import StreamState, TacForcingPolicy

log = logging.getLogger(__name__)
Result = tuple[StreamState, np.ndarray, Timing]


@dataclass
class _Job:
    kind: str  # "start" | "step"
    args: tuple
    deadline: float | None
    enqueued: float = field(default_factory=time.perf_counter)
    future: Future = field(default_factory=Future)


class MicroBatcher:
    def __init__(
        self,
        policy: TacForcingPolicy,
        max_batch: int = 32,
        max_wait_s: float = 0.002,
        busy_hint: Callable[[], int] = lambda: 0,
    ) -> None:
        self.policy, self.max_batch, self.max_wait_s = policy, max(1, max_batch), max_wait_s
        self.busy_hint = busy_hint
        self._queue: queue.SimpleQueue[_Job | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="tacforcing-model", daemon=True)
        self._stopped = threading.Event()
        self._thread.start()

    # ---------------------------------------------------------------- caller side
    def start(
        self, obs: dict, tactile: np.ndarray | None, seed: int, deadline: float | None = None
    ) -> Result:
        return self._submit(_Job("start", (obs, tactile, seed), deadline))

    def step(self, state: StreamState, tactile: np.ndarray | None, deadline: float | None = None) -> Result:
        return self._submit(_Job("step", (state, tactile), deadline))

    def _submit(self, job: _Job) -> Result:
        if self._stopped.is_set():
            raise PolicyError(Code.UNAVAILABLE, "server is shutting down")
        self._queue.put(job)
        return job.future.result()

    def stop(self) -> None:
        """Finish the queued jobs, then end the thread."""
        self._stopped.set()
        self._queue.put(None)
        self._thread.join(timeout=30)

    # ---------------------------------------------------------------- model thread
    def _run(self) -> None:
        while True:
            batch = self._collect()
            if batch is None:
                return
            for kind in ("start", "step"):
                jobs = [j for j in batch if j.kind == kind and self._alive(j)]
                if jobs:
                    self._execute(kind, jobs)

    def _collect(self) -> list[_Job] | None:
        first = self._queue.get()
        if first is None:
            return None
        batch, until = [first], time.perf_counter() + self.max_wait_s
        while len(batch) < self.max_batch:
            try:
                job = self._queue.get_nowait()
            except queue.Empty:
                remaining = until - time.perf_counter()
                if remaining <= 0 or len(batch) >= self.busy_hint():
                    break
                try:
                    job = self._queue.get(timeout=remaining)
                except queue.Empty:
                    break
            if job is None:  # stop: serve what we have, then exit on the next get
                self._queue.put(None)
                break
            batch.append(job)
        return batch

    @staticmethod
    def _alive(job: _Job) -> bool:
        if job.deadline is not None and time.monotonic() > job.deadline:
            job.future.set_exception(
                PolicyError(Code.DEADLINE_EXCEEDED, "deadline passed before the model ran")
            )
            return False
        return True

    def _execute(self, kind: str, jobs: list[_Job]) -> None:
        began = time.perf_counter()
        try:
            states, blocks = self._call(kind, jobs)
        except Exception:
            if len(jobs) > 1:  # isolate the faulty session: the others must not pay for it
                for job in jobs:
                    self._execute(kind, [job])
                return
            log.exception("model %s failed", kind)
            jobs[0].future.set_exception(PolicyError(Code.INTERNAL, "the model failed on this request"))
            return
        done = time.perf_counter()
        for job, state, block in zip(jobs, states, blocks, strict=True):
            timing = Timing(
                queue_us=int((began - job.enqueued) * 1e6),
                compute_us=int((done - began) * 1e6),
                batch_size=len(jobs),
            )
            job.future.set_result((state, block, timing))

    def _call(self, kind: str, jobs: list[_Job]) -> tuple[list[StreamState], np.ndarray]:
        tactiles = [j.args[1] for j in jobs]
        touch = None if any(t is None for t in tactiles) else tactiles
        if kind == "start":
            return self.policy.start_batch([j.args[0] for j in jobs], touch, [j.args[2] for j in jobs])
        return self.policy.step_batch([j.args[0] for j in jobs], touch)
