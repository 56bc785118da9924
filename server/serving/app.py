"""One serving process: one model, one session store, one batcher, and a listener per transport
(:data:`~tacforcing.server.serving.listeners.LISTENERS`: gRPC and ZeroMQ, openpi's websocket when asked) over them.

Shutdown (SIGTERM/SIGINT or :meth:`ServingApp.drain`): health turns NOT_SERVING and new sessions
are refused (UNAVAILABLE) for ``drain_s`` so load balancers move new robots elsewhere; then both
transports stop taking calls, in-flight calls finish (up to ``grace_s``), the model thread ends.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import signal
import threading
from collections.abc import Iterable
from typing import TYPE_CHECKING

from tacforcing.client.transports import TRANSPORTS
from tacforcing.server.model import TacForcingPolicy
from tacforcing.server.serving.core import CoreLimits, PolicyCore, new_core
from tacforcing.server.serving.listeners import Listener, start_listeners
from tacforcing.server.serving.memory import session_budget
from tacforcing.server.serving.observe import Observer, Observers, SessionLog
from tacforcing.server.serving.options import AppOptions
from tacforcing.server.serving.sessions import SessionStore

if TYPE_CHECKING:
    from tacforcing.server.serving.metrics import MetricsEndpoint
    from tacforcing.server.serving.rerun_log import RerunObserver

log = logging.getLogger("tacforcing.serve")


def only(transports: Iterable[str], opt: AppOptions | None = None) -> AppOptions:
    """``opt`` with just the listeners named (keys of ``TRANSPORTS``, which are also the names of
    :class:`AppOptions`' listener fields), each on a free port when it had none configured."""
    opt, wanted = opt or AppOptions(), set(transports)
    unknown = wanted - set(TRANSPORTS)
    if unknown:
        raise ValueError(f"unknown transport(s) {sorted(unknown)} (one of {', '.join(TRANSPORTS)})")
    return dataclasses.replace(opt, **{name: None for name in TRANSPORTS if name not in wanted})


class ServingApp:
    def __init__(self, policy: TacForcingPolicy, opt: AppOptions, store: SessionStore | None = None) -> None:
        self.opt = opt
        model = getattr(policy, "model", None)  # a stand-in policy (benchmarks) may have none
        if model is not None:  # a session replays bit for bit whatever its batch
            model.batch_invariant = opt.batch_invariant
        self.store = store or SessionStore(
            opt.max_sessions,
            opt.session_ttl_s,
            opt.max_session_age_s,
            max_bytes=session_budget(opt.session_memory_mb, str(policy.device)),
        )
        self.core: PolicyCore = new_core(
            policy,
            self.store,
            opt.batching,
            opt.max_batch,
            opt.max_wait_s,
            CoreLimits(opt.max_message_bytes),
            opt.replica_id,
            opt.parallel_from,
        )
        self.core.observer = Observers(*self._observers(policy, opt))
        try:
            self.listeners: dict[str, Listener] = start_listeners(self.core, opt)
        except BaseException:  # a port taken: nothing of ours keeps running
            self._close_observers()
            raise
        self._stopped = threading.Event()
        self._sweeper = threading.Thread(target=self._sweep, name="session-sweeper", daemon=True)
        self._sweeper.start()
        # The memory estimate runs a model call: after the listeners serve, not before (a restart
        # is back sooner; the store learns every session's size anyway, and this call warms up).
        threading.Thread(
            target=self._measure_session, args=(policy,), name="session-size", daemon=True
        ).start()
        self._log_ready(policy)

    def _observers(self, policy: TacForcingPolicy, opt: AppOptions) -> list[Observer]:
        """The session log, and the Rerun recording and metrics when asked for."""
        self.metrics: MetricsEndpoint | None = None
        self.rerun: RerunObserver | None = None
        observers: list[Observer] = [SessionLog()]
        if opt.rerun is not None:  # rerun is imported only when a recording is asked for
            from tacforcing.server.serving.rerun_log import RerunObserver
            from tacforcing.server.serving.rerun_writer import RerunWriter

            self.rerun = RerunObserver(opt.rerun, RerunWriter(opt.rerun, policy.config))
            observers.append(self.rerun)
        if opt.metrics is not None:  # prometheus_client is imported only when metrics are on
            from tacforcing.server.serving.metrics import ServingMetrics

            counting = ServingMetrics(self.core, rerun=self.rerun)
            observers.insert(0, counting)
            self.metrics = counting.serve(opt.metrics)
        return observers

    def _measure_session(self, policy: TacForcingPolicy) -> None:
        size = policy.session_bytes()
        self.store.session_bytes = max(self.store.session_bytes, size)

    def address(self, transport: str) -> str:
        """Where clients of ``transport`` (a key of ``TRANSPORTS``) connect."""
        if transport not in self.listeners:
            raise ValueError(f"no {transport!r} listener (serving {', '.join(self.listeners) or 'nothing'})")
        return self.listeners[transport].address

    def _log_ready(self, policy: TacForcingPolicy) -> None:
        cfg = policy.config
        log.info(
            "model %s (mode %s, K=%d B=%d S=%d, d_a=%d) on %s",
            policy.model_id,
            cfg.mode,
            cfg.num_blocks,
            cfg.block_size,
            cfg.steps_per_block,
            cfg.action_dim,
            policy.device,
        )
        for listener in self.listeners.values():
            log.info("%s", listener.describe())
        if self.metrics is not None:
            log.info("%s", self.metrics.describe())
        if self.rerun is not None:
            log.info("%s", self.rerun.describe())
        log.info(
            "sessions: max %d, idle TTL %g s, age cap %g s; batching %s",
            self.opt.max_sessions,
            self.opt.session_ttl_s,
            self.opt.max_session_age_s,
            f"on (max {self.opt.max_batch}, wait {self.opt.max_wait_s * 1e3:g} ms)"
            if self.opt.batching
            else "off",
        )
        threads, wait = self.core.batcher.threads, os.environ.get("OMP_WAIT_POLICY", "unset")
        if threads is not None and threads.parallel_from:
            log.info(
                "model calls of %d+ sessions on %d torch threads, smaller ones on 1 (OMP_WAIT_POLICY=%s)",
                threads.parallel_from,
                threads.most,
                wait,
            )
        elif threads is not None:
            log.info("every model call on %d torch threads (OMP_WAIT_POLICY=%s)", threads.most, wait)

    def _sweep(self) -> None:
        period = max(0.05, min(5.0, self.opt.session_ttl_s / 4))
        while not self._stopped.wait(period):
            if n := self.store.sweep():
                log.info("evicted %d expired session(s)", n)

    def drain(self) -> None:
        """Graceful stop (idempotent)."""
        if self._stopped.is_set():
            return
        log.info("draining: health NOT_SERVING, new sessions refused for %g s", self.opt.drain_s)
        self.core.begin_drain()
        for listener in self.listeners.values():
            listener.set_serving(False)
        threading.Event().wait(self.opt.drain_s)
        for listener in self.listeners.values():
            listener.stop(self.opt.grace_s)
        self.core.batcher.stop()
        self._close_observers()
        self._stopped.set()
        log.info("stopped")

    def _close_observers(self) -> None:
        if self.rerun is not None:  # after the last reply: the recording holds every block served
            self.rerun.close()
        if self.metrics is not None:
            self.metrics.stop()

    def wait(self) -> None:
        """Block until SIGTERM/SIGINT (main thread only), then drain."""
        done = threading.Event()
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: done.set())
        while not done.wait(0.5):
            pass
        self.drain()
