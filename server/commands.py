"""Light argparse registration of the server-side commands; heavy imports happen when they run."""

from __future__ import annotations

import argparse

from tacforcing.client.transports import DEFAULT_TRANSPORT
from tacforcing.server.evaluation.transports import EVAL_TRANSPORTS, INPROC


def register_bench_model(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("model", help="streaming vs re-planning compute per block, state size, params")
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--mode", default="tacforcing", choices=["base", "fixed_tactile", "no_eata", "tacforcing"])
    p.add_argument("--repeats", type=int, default=45)

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.benchmarks.model_bench import bench_model_command

        return bench_model_command(args)

    p.set_defaults(func=run)


def register_train(subparsers: argparse._SubParsersAction) -> None:
    from tacforcing.client.options import add_options, options_from
    from tacforcing.server.training.options import TrainOptions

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
    p.add_argument(
        "--checkpoint", required=True, help="checkpoint folder (model.safetensors, config.json, …)"
    )
    p.add_argument("--task", default="all", help="a task name (lift_can, …) or all")
    p.add_argument("--episodes", type=int, default=50, help="episodes per task")
    p.add_argument(
        "--transport",
        default=INPROC,
        choices=EVAL_TRANSPORTS,
        help=f"{INPROC} = the core in-process, no wire",
    )
    p.add_argument(
        "--seed0", type=int, default=None, help="first evaluation seed (default: disjoint from demos)"
    )
    p.add_argument(
        "--steps-per-block",
        type=int,
        default=None,
        help="sample with S steps per block instead of the checkpoint's (training does not fix S)",
    )
    p.add_argument("--json", help="write per-episode results and the summary here")
    p.add_argument("--device", default="cpu")

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.evaluation.commands import eval_command

        return eval_command(args)

    p.set_defaults(func=run)


def register_demo(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo", help="shipped checkpoint + in-process gRPC server + simulated robots + Rerun"
    )
    p.add_argument("--checkpoint", default=None, help="default: the checkpoint shipped in the package")
    p.add_argument("--task", default="all", help="a task name or all")
    p.add_argument("--episodes", type=int, default=2, help="episodes per task")
    p.add_argument("--transport", default=DEFAULT_TRANSPORT, choices=EVAL_TRANSPORTS)
    p.add_argument("--rerun", default="tacforcing_demo.rrd", help="recording file, or none")
    p.add_argument("--device", default="cpu")

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.evaluation.demo import demo_command

        return demo_command(args)

    p.set_defaults(func=run)


def register_bench_train(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="training samples/s, s per 1000 steps, evaluation episodes/min")
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--image-size", type=int, default=32)
    p.add_argument("--preset", default="small", choices=["small", "default"])
    p.add_argument("--checkpoint", default=None, help="for the evaluation figure (default: the shipped one)")
    p.add_argument("--eval-episodes", type=int, default=2, help="per task")

    def run(args: argparse.Namespace) -> int:
        from tacforcing.server.benchmarks.train_bench import bench_train_command

        return bench_train_command(args)

    p.set_defaults(func=run)
