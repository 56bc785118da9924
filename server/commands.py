"""Light argparse registration of the server-side commands; heavy imports happen when they run.

Every command's flags come from its options dataclass (:func:`tacforcing.client.options.add_options`);
its body is a ``module:function`` that takes those options and is imported only when it runs.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
from collections.abc import Callable

from tacforcing.client.options import add_options, options_from
from tacforcing.client.threads import apply_thread_policy
from tacforcing.server.benchmarks.options import BenchModelOptions, BenchServeOptions, BenchTrainOptions
from tacforcing.server.evaluation.options import DemoOptions, EvalOptions
from tacforcing.server.imitation.options import DaggerOptions
from tacforcing.server.training.options import TrainOptions


def command(subparsers: argparse._SubParsersAction, name: str, help: str, options: type, body: str) -> None:
    """Add ``name`` with the flags of ``options``; running it calls ``body`` ("module:function")."""
    p = subparsers.add_parser(name, help=help)
    add_options(p, options)

    def run(args: argparse.Namespace) -> int:
        opts = options_from(args, options)
        # Before the body's module loads torch: its threads (the command's --torch-threads, else
        # OMP_NUM_THREADS as torchrun sets it per rank, else every core), idle ones sleeping,
        # numpy's BLAS on one thread (client/threads.py).
        env = os.environ.get("OMP_NUM_THREADS", "")
        default = int(env) if env.isdigit() and int(env) > 0 else os.cpu_count() or 1
        apply_thread_policy(getattr(opts, "torch_threads", None) or default)
        module, function = body.split(":")
        return getattr(importlib.import_module(module), function)(opts)

    p.set_defaults(func=run)


def plugin(name: str, help: str, options: type, body: str) -> Callable[[argparse._SubParsersAction], None]:
    """An entry-point ``register(subparsers)`` for :func:`command`."""
    return functools.partial(command, name=name, help=help, options=options, body=body)


_BENCH, _EVAL = "tacforcing.server.benchmarks", "tacforcing.server.evaluation"
register_bench_model = plugin(
    "model",
    "streaming vs re-planning compute per block, state size, params",
    BenchModelOptions,
    f"{_BENCH}.model_bench:bench_model_command",
)
register_bench_train = plugin(
    "train",
    "training samples/s, s per 1000 steps, evaluation episodes/min",
    BenchTrainOptions,
    f"{_BENCH}.train_bench:bench_train_command",
)
register_bench_serve = plugin(
    "serve", "serving latency and capacity on loopback", BenchServeOptions, f"{_BENCH}.serving.main:run_bench"
)
register_train = plugin(
    "train",
    "train a policy on recorded demonstrations (resumes from --out)",
    TrainOptions,
    "tacforcing.server.training.trainer:train_command",
)
register_eval = plugin(
    "eval",
    "closed-loop success of a checkpoint on the simulator's tasks",
    EvalOptions,
    f"{_EVAL}.commands:eval_command",
)
register_demo = plugin(
    "demo",
    "shipped checkpoint + in-process gRPC server + simulated robots + Rerun",
    DemoOptions,
    f"{_EVAL}.demo:demo_command",
)
register_dagger = plugin(
    "dagger",
    "DAgger rounds: train, roll out, let the expert label the visited states, aggregate (resumes from --out)",
    DaggerOptions,
    "tacforcing.server.imitation.dagger:dagger_command",
)
