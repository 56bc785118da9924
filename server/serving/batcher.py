"""Cross-session micro-batching, leader/follower: the pending steps of many sessions run as one
``step_batch`` call (and pending chunk starts as one ``start_batch``), on a caller's own thread.

A request that arrives while no model call is running becomes the *leader*: it runs a model call at
once, on its own thread (no hand-off to a model thread), over itself and whatever else is pending.
Requests that arrive while a call runs are *followers*: they queue, and when the call ends the
oldest of them is woken to lead the next call over all of them. Nobody waits for sessions that
have sent nothing: the only wait (at most ``max_wait_s``) is for requests the server has already
received and is still decoding or validating (:meth:`MicroBatcher.arriving`), so a lone push runs
at once however many idle sessions are open. ``max_batch=1`` is plain serial serving
(``--no-batching``) through the same code, which keeps comparisons fair.

One caller may bring several jobs at once (:meth:`MicroBatcher.run_all`: the ZeroMQ listener's
thread, with every request it read since its last call): they queue together, and the caller leads
or follows for each in turn, so they share a model call with each other and with anyone pending.

In the streaming modes a lead makes one model call over every pending start and push
(``start_step_batch``: a start's first block takes the same S sampling steps as a push, so both
share one expert pass, bit-identical to serving each alone). Where they cannot mix (a synchronous
expert), it calls the pending pushes first (``step_batch``) and, when the leader's own job is a
chunk start, the pending starts after them (``start_batch``). Each job is handed over as soon as
its own call ends: a follower is woken then, and a job of the leading thread itself goes to its
``on_done`` callback (the ZeroMQ listener sends the reply there).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import Timing
from tacforcing.server.model import StreamState, TacForcingPolicy
from tacforcing.server.serving.jobs import Job, Kind, Result, StartJob, StepJob
from tacforcing.server.serving.options import AppOptions
from tacforcing.server.serving.threads import CallThreads

log = logging.getLogger(__name__)
_ANY_THREADS = contextlib.nullcontext()  # a batcher without CallThreads leaves them as they are


@dataclass
class BatchStats:
    """The batcher's own counters (read them without a lock: they are for tests and reports)."""

    calls: int = 0  # model calls made
    jobs: int = 0  # requests served by them
    largest: int = 0  # largest batch
    lingers: int = 0  # model calls that first waited for requests already received
    handoffs: int = 0  # times a follower was woken to lead the next call


def _locked() -> threading.Lock:
    lock = threading.Lock()
    lock.acquire()
    return lock


class _Arriving:
    """The ``with`` block of :meth:`MicroBatcher.arriving` (a class: it is on every request's path,
    where a generator-based context manager costs several microseconds more)."""

    __slots__ = ("_batcher",)

    def __init__(self, batcher: MicroBatcher) -> None:
        self._batcher = batcher

    def __enter__(self) -> None:
        with self._batcher._lock:
            self._batcher._arriving += 1

    def __exit__(self, kind: type | None, *_: object) -> None:
        with self._batcher._lock:
            self._batcher._arriving -= 1
            if kind is not None:
                self._batcher._cond.notify_all()  # it will not come: a lingering leader stops waiting


class MicroBatcher:
    def __init__(
        self,
        policy: TacForcingPolicy,
        max_batch: int = AppOptions.max_batch,
        max_wait_s: float = AppOptions.max_wait_s,
        threads: CallThreads | None = None,
    ) -> None:
        self.policy, self.max_batch, self.max_wait_s = policy, max(1, max_batch), max_wait_s
        self.threads = threads  # None: the calling thread's torch threads, whatever the batch
        self._mixes = bool(getattr(policy, "mixes_starts_and_steps", False))
        self.stats = BatchStats()
        # One lock: ``with self._lock`` to hold it (C code; the Condition's ``with`` runs Python on
        # every request), ``self._cond`` over the same lock to wait and wake.
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._pending: list[Job] = []
        self._leading = False
        self._arriving = 0
        self._stopped = False

    # ---------------------------------------------------------------- caller side
    def start(
        self, obs: dict, tactile: np.ndarray | None, seed: int, deadline: float | None = None
    ) -> Result:
        return self._result(self.run_all([StartJob(obs, tactile, seed, deadline)])[0])

    def step(self, state: StreamState, tactile: np.ndarray | None, deadline: float | None = None) -> Result:
        return self._result(self.run_all([StepJob(state, tactile, deadline)])[0])

    @staticmethod
    def _result(job: Job) -> Result:
        if job.error is not None:
            raise job.error
        assert job.result is not None
        return job.result

    def arriving(self) -> _Arriving:
        """Mark a request received but not yet submitted (decoding, validating) for a ``with``
        block: a leader may wait up to ``max_wait_s`` for it to join its call. Leave the block
        before taking a session lock."""
        return _Arriving(self)

    def run_all(self, jobs: list[Job], on_done: Callable[[Job], None] | None = None) -> list[Job]:
        """Run ``jobs`` (one caller's, in order) and return them, each with its result or error;
        a stopped batcher gives each the UNAVAILABLE error. ``on_done(job)`` runs on this thread for
        each job as soon as this thread learns it is done (right after its model call when this
        thread leads it), once per job; its exceptions are logged, never raised here."""
        if not jobs:
            return jobs
        me = threading.get_ident()
        for job in jobs:
            job.owner, job.on_done = me, on_done
        with self._lock:
            if self._stopped:
                for job in jobs:
                    job.error = PolicyError(Code.UNAVAILABLE, "server is shutting down")
                _report(jobs)
                return jobs
            solo = len(jobs) == 1 and not (self._leading or self._pending or self._arriving)
            if solo:  # nobody to batch with, nobody to wait for: the call at once, no queue
                self._leading = True
            else:
                for job in jobs:
                    job.wake = _locked()
                self._pending.extend(jobs)
                lead = not self._leading
                if lead:
                    self._leading = True
                else:
                    self._cond.notify_all()  # a lingering leader counts them
        if solo:
            self._solo(jobs[0])
            return jobs
        for i, job in enumerate(jobs):
            if not (lead and i == 0):
                job.wake.acquire()  # type: ignore[union-attr]  # released: done elsewhere, or lead
            _report(jobs)  # what other leaders' calls finished meanwhile, before leading one
            if not job.done:
                self._lead(job)
                _report(jobs)
        return jobs

    def pending(self) -> int:
        """Requests queued for the next model call (not counting one running now)."""
        with self._lock:
            return len(self._pending)

    def stop(self, timeout_s: float = 30.0) -> None:
        """Refuse new requests (UNAVAILABLE); the ones already queued are still served."""
        with self._cond:
            self._stopped = True
            self._cond.wait_for(lambda: not self._leading, timeout_s)

    # ---------------------------------------------------------------- the leader
    def _lead(self, own: Job) -> None:
        """Model calls until ``own`` is done, then the lead passes on. A policy that mixes them
        (``mixes_starts_and_steps``) serves every pending start and push in one call. Otherwise the
        pending pushes go first, then (if ``own`` is a chunk start) the pending starts; a thread
        whose push is done returns at once, and the starts left are led by one of their threads."""
        try:
            if self._mixes:
                self._run_batch(self._take(None, linger=True), own)
                return
            kinds = (Kind.PUSH,) if own.kind is Kind.PUSH else (Kind.PUSH, own.kind)
            for first, kind in enumerate(kinds):
                if own.done:
                    break
                self._run_batch(self._take(kind, linger=first == 0), own)
        finally:
            self._pass_lead()

    def _solo(self, job: Job) -> None:
        """The model call of a lone job, led by its own thread; then the lead passes on to
        whatever arrived meanwhile. (:meth:`_run_batch` for a batch of one, written out: it is
        the path of most requests.)"""
        try:
            if self._alive(job):
                self._execute([job])
        finally:
            if not job.done:  # only if the model call itself was interrupted
                job.error = PolicyError(Code.INTERNAL, "the model call was interrupted")
            if job.on_done is not None:
                _report([job])
            self._pass_lead()

    def _run_batch(self, batch: list[Job], own: Job) -> None:
        """One model call over ``batch``; each job is handed over the moment it is done."""
        try:
            alive = [j for j in batch if self._alive(j)]
            if alive:
                self._execute(alive)
        finally:
            for job in batch:
                if not job.done:  # only if the model call itself was interrupted
                    job.error = PolicyError(Code.INTERNAL, "the model call was interrupted")
            me = threading.get_ident()
            _report([j for j in batch if j.owner == me])  # the leading thread's own: on_done now
            for job in batch:
                if job is not own:
                    job.wake.release()  # type: ignore[union-attr]  # queued: it has one

    def _take(self, kind: Kind | None, linger: bool) -> list[Job]:
        """Up to ``max_batch`` pending jobs of ``kind`` (None: of any kind), oldest first; with
        ``linger``, first wait (at most ``max_wait_s``) for requests already received and still
        being decoded."""
        with self._cond:
            if linger and self.max_wait_s > 0 and len(self._pending) < self.max_batch and self._arriving:
                self.stats.lingers += 1
                until = time.monotonic() + self.max_wait_s
                while len(self._pending) < self.max_batch and self._arriving:
                    remaining = until - time.monotonic()
                    if remaining <= 0:
                        break
                    self._cond.wait(remaining)
            batch, rest = [], []
            for job in self._pending:
                ok = kind is None or job.kind is kind
                (batch if ok and len(batch) < self.max_batch else rest).append(job)
            self._pending = rest
        return batch

    def _pass_lead(self) -> None:
        with self._lock:
            if not self._pending:
                self._leading = False
                if self._stopped:
                    self._cond.notify_all()  # stop() waits for the last call to end
                return
            nxt = self._pending[0]
            self.stats.handoffs += 1
        nxt.wake.release()  # type: ignore[union-attr]

    @staticmethod
    def _alive(job: Job) -> bool:
        if job.deadline is not None and time.monotonic() > job.deadline:
            job.error = PolicyError(Code.DEADLINE_EXCEEDED, "deadline passed before the model ran")
            return False
        return True

    def _execute(self, jobs: list[Job]) -> None:
        threads = _ANY_THREADS if self.threads is None else self.threads.running(len(jobs))
        began = time.perf_counter()
        try:
            with threads:
                jobs, states, blocks = self._call(jobs)
        except Exception:
            if len(jobs) > 1:  # isolate the faulty session: the others must not pay for it
                for job in jobs:
                    self._execute([job])
                return
            log.exception("model %s failed", jobs[0].kind.value)
            jobs[0].error = PolicyError(Code.INTERNAL, "the model failed on this request")
            return
        done = time.perf_counter()
        n, stats = len(jobs), self.stats
        stats.calls += 1
        stats.jobs += n
        stats.largest = max(stats.largest, n)
        compute_us = int((done - began) * 1e6)
        for job, state, block in zip(jobs, states, blocks, strict=True):
            job.result = (state, block, Timing(int((began - job.enqueued) * 1e6), compute_us, 0, n))

    def _call(self, jobs: list[Job]) -> tuple[list[Job], list[StreamState], list[np.ndarray]]:
        """One model call: (the jobs in the order of the results, their states, their blocks)."""
        lone = jobs[0]
        if len(jobs) == 1 and isinstance(lone, StepJob):  # a lone push: no lists to sort it into
            tactile = lone.tactile
            states, blocks = self.policy.step_batch([lone.state], None if tactile is None else [tactile])
            return jobs, states, list(blocks)
        starts = [j for j in jobs if isinstance(j, StartJob)]
        steps = [j for j in jobs if isinstance(j, StepJob)]
        step_args = ([j.state for j in steps], _touch(steps))
        if not starts:
            states, blocks = self.policy.step_batch(*step_args)
            return steps, states, list(blocks)
        start_args = ([j.obs for j in starts], _touch(starts), [j.seed for j in starts])
        if not steps:
            states, blocks = self.policy.start_batch(*start_args)
            return starts, states, list(blocks)
        # both: only a mixing policy gets them (see _lead)
        opened, first, stepped, nxt = self.policy.start_step_batch(*start_args, *step_args)
        return starts + steps, opened + stepped, [*first, *nxt]


def _touch(jobs: list[StartJob] | list[StepJob]) -> list[np.ndarray] | None:
    """The jobs' tactile frames, or None when any is missing (a mode that reads no touch)."""
    tactiles = [j.tactile for j in jobs]
    for tactile in tactiles:  # a loop: any() over a generator costs more on every request
        if tactile is None:
            return None
    return tactiles


def _report(jobs: list[Job]) -> None:
    """``on_done`` for each done job not reported yet, in order."""
    for job in jobs:
        if job.done and not job.reported and job.on_done is not None:
            job.reported = True
            try:
                job.on_done(job)
            except Exception:
                log.exception("delivering a %s result failed", job.kind.value)
