"""Child processes of the benchmark: the policy server and the echo floors (own GIL each)."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from tacforcing.server.benchmarks.serving.echo import echo_main
from tacforcing.server.serving.options import AppOptions

# Children that did not exit cleanly once stopped (a line each: what, exit code; -6 = SIGABRT, as
# a C++ runtime's "terminate called …" at interpreter exit ends): the bench reports them.
ABNORMAL_EXITS: list[str] = []


def _rss_bytes() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def _server_app(
    config_name: str,
    batching: bool,
    max_sessions: int,
    noop: bool,
    rerun_save: str | None,
    device: str,
    parallel_from: int,
) -> tuple[Any, Any]:
    """(the policy, the serving app) of a bench server child."""
    from tacforcing.server.benchmarks.serving.noop_policy import NoopPolicy
    from tacforcing.server.model import ModelConfig, random_policy, tiny_config
    from tacforcing.server.serving.app import AppOptions, ServingApp
    from tacforcing.server.serving.grpc_service import GrpcOptions
    from tacforcing.server.serving.options import RerunOptions
    from tacforcing.server.serving.zmq_service import ZmqOptions

    config = tiny_config() if config_name == "tiny" else ModelConfig()
    policy = NoopPolicy(config) if noop else random_policy(config, device=device)
    opts = AppOptions(
        grpc=GrpcOptions(port=0, max_workers=128),
        zmq=ZmqOptions(port=0),
        batching=batching,
        parallel_from=parallel_from,
        max_sessions=max_sessions,
        # The idle levels hold sessions open untouched for as long as their rounds take: on a slow
        # machine that passed the default 60 s and evicted them mid-measurement.
        session_ttl_s=3600.0,
        drain_s=0.0,
        grace_s=2.0,
        rerun=None if rerun_save is None else RerunOptions(save=Path(rerun_save)),
    )
    return policy, ServingApp(policy, opts)  # type: ignore[arg-type]


def _answer(cmd: object, policy: Any, app: Any) -> object:
    """The reply to one of the parent's questions about the running server."""
    if cmd == "rss":
        return _rss_bytes()
    if cmd == "rerun":  # what the recorder did so far: events written, dropped
        rec = app.rerun
        return {"written": rec.written, "dropped": rec.dropped} if rec else None
    if cmd == "batch_counts":  # the batcher's model calls and the requests they served so far
        stats = app.core.batcher.stats
        return stats.calls, stats.jobs
    if isinstance(cmd, tuple) and cmd[0] == "model_step_ms":  # ("model_step_ms", repeats)
        from tacforcing.server.benchmarks.serving.model_gain import step_ms_by_sessions

        return step_ms_by_sessions(policy, repeats=cmd[1], threads=app.core.batcher.threads)
    raise ValueError(f"unknown command {cmd!r}")


def _server_main(conn: Connection, config_name: str, batching: bool, torch_threads: int, *args: Any) -> None:
    """A bench server child: ``args`` are :func:`_server_app`'s after ``batching``."""
    import gc
    import logging

    from tacforcing.server.serving.options import prefer_passive_openmp

    prefer_passive_openmp()  # as `tacforcing serve`: before torch is imported
    import torch

    logging.basicConfig(level=logging.WARNING)
    torch.set_num_threads(torch_threads)
    policy, app = _server_app(config_name, batching, *args)
    conn.send({name: app.address(name) for name in app.listeners})
    while (cmd := conn.recv()) != "stop":
        conn.send(_answer(cmd, policy, app))
    app.drain()
    # Release the servers now, while the interpreter is whole. Left to its finalization, a gRPC
    # server beside a model that had served an overloaded level ended this child with "terminate
    # called without an active exception" (SIGABRT) in 3 of 5 probes; released here, in none of 6.
    # `tacforcing serve` after the same overload exits 0 (5 of 5).
    app.listeners.clear()
    del app
    gc.collect()
    conn.send("stopped")


@dataclass
class Child:
    process: mp.Process
    conn: Connection
    hello: object
    what: str = "child"

    def ask(self, cmd: object) -> object:
        self.conn.send(cmd)
        return self.conn.recv()

    def close(self) -> None:
        if self.process.is_alive():
            with contextlib.suppress(OSError, EOFError):
                self.ask("stop")
            self.process.join(timeout=20)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout=5)
            ABNORMAL_EXITS.append(f"{self.what}: did not stop within 20 s, terminated")
        elif self.process.exitcode:
            ABNORMAL_EXITS.append(f"{self.what}: exit code {self.process.exitcode}")


def spawn(target, *args, what: str = "child") -> Child:  # noqa: ANN001 - a module-level function
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=target, args=(child, *args), daemon=True)
    proc.start()
    return Child(proc, parent, parent.recv(), what)


def start_server(
    config_name: str,
    batching: bool,
    torch_threads: int = 1,
    max_sessions: int = 512,
    noop: bool = False,
    rerun_save: str | None = None,
    device: str = "cpu",
    parallel_from: int = AppOptions.parallel_from,
) -> Child:
    """A serving app over the real (random-weight) model on ``device``, or a :class:`NoopPolicy` of
    its shapes; with ``rerun_save``, recording every session to that .rrd file."""
    what = f"server ({config_name}, {'no-op' if noop else 'model'}, batching {'on' if batching else 'off'})"
    args = (config_name, batching, torch_threads, max_sessions, noop, rerun_save, device, parallel_from)
    return spawn(_server_main, *args, what=what)


def start_echo() -> Child:
    """Every echo floor in one child; ``hello`` = {"tcp": port, "zmq": port, "grpc": port}."""
    return spawn(echo_main, what="echo servers")
