"""Light argparse registration of the server-side commands; heavy imports happen when they run.

Every command's flags come from its options dataclass (:func:`tacforcing.client.options.add_options`).
"""

from __future__ import annotations

import argparse

from tacforcing.client.options import add_options, options_from
from tacforcing.server.benchmarks.options import BenchModelOptions, BenchServeOptions, BenchTrainOptions
from tacforcing.server.evaluation.options import DemoOptions, EvalOptions
from tacforcing.server.training.options import TrainOptions


def register_bench_model(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("model", help="streaming vs re-planning compute per block, state size, params")
    add_options(p, BenchModelOptions)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.benchmarks.model_bench import bench_model_command

        return bench_model_command(options_from(args, BenchModelOptions))

    p.set_defaults(func=run)


def register_bench_train(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="training samples/s, s per 1000 steps, evaluation episodes/min")
    add_options(p, BenchTrainOptions)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.benchmarks.train_bench import bench_train_command

        return bench_train_command(options_from(args, BenchTrainOptions))

    p.set_defaults(func=run)


def register_bench_serve(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="serving latency and capacity on loopback")
    add_options(p, BenchServeOptions)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.benchmarks.serving.main import run_bench

        return run_bench(options_from(args, BenchServeOptions))

    p.set_defaults(func=run)


def register_train(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="train a policy on recorded demonstrations (resumes from --out)")
    add_options(p, TrainOptions)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.training.trainer import Trainer

        trainer = Trainer(options_from(args, TrainOptions))
        path = trainer.run()
        if trainer.rank == 0:
            print(f"checkpoint: {path}")
        return 0

    p.set_defaults(func=run)


def register_eval(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="closed-loop success of a checkpoint on the simulator's tasks")
    add_options(p, EvalOptions)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.evaluation.commands import eval_command

        return eval_command(options_from(args, EvalOptions))

    p.set_defaults(func=run)


def register_demo(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo", help="shipped checkpoint + in-process gRPC server + simulated robots + Rerun"
    )
    add_options(p, DemoOptions)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.evaluation.demo import demo_command

        return demo_command(options_from(args, DemoOptions))

    p.set_defaults(func=run)
