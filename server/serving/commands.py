"""`tacforcing serve`: the parser only; heavy imports happen when they run."""

from __future__ import annotations

import argparse

from tacforcing.client.options import add_options, options_from
from tacforcing.server.serving.options import AppOptions, ModelSource, ServeOptions, prefer_passive_openmp


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="run the policy server (gRPC + ZeroMQ)")
    add_options(p.add_mutually_exclusive_group(), ModelSource)
    add_options(p, ServeOptions)
    add_options(
        p, AppOptions, skip=("grpc", "zmq", "openpi", "metrics", "rerun", "max_wait_s", "max_message_bytes")
    )
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    prefer_passive_openmp()  # before serve_main imports torch
    from tacforcing.server.serving.serve_main import serve

    return serve(
        options_from(args, ModelSource), options_from(args, ServeOptions), options_from(args, AppOptions)
    )
