"""Light argparse registration of the server-side commands; heavy imports happen when they run."""

from __future__ import annotations

import argparse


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
