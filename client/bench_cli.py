"""`tacforcing bench <what>`: benchmarks registered under the ``tacforcing.bench`` entry-point group."""

from __future__ import annotations

import argparse

from tacforcing.client.cli import register_plugins


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench", help="run a benchmark and print (and optionally save) its figures"
    )
    inner = parser.add_subparsers(dest="bench", metavar="WHAT")
    register_plugins(inner, "tacforcing.bench")
    parser.set_defaults(func=lambda args: parser.print_help() or 2)
