"""`tacforcing serve` and `tacforcing bench serve`: parsers only; heavy imports happen when they run."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="run the policy server (gRPC + ZeroMQ)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", type=Path,
                     help="checkpoint folder (model.safetensors + config.json + ...); default: the shipped demo one")
    src.add_argument("--random-init", action="store_true", help="serve an untrained model (tests, benchmarks)")
    p.add_argument("--config", choices=("tiny", "default"), default="default", help="config for --random-init")
    p.add_argument("--mode", default=None, help="ablation mode for --random-init (default: the config's)")
    p.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (0.0.0.0 for every interface)")
    p.add_argument("--grpc-port", type=int, default=50051, help="gRPC port (0 = any free; -1 = off)")
    p.add_argument("--zmq-port", type=int, default=5555, help="ZeroMQ port (0 = any free; -1 = off)")
    p.add_argument("--max-sessions", type=int, default=64)
    p.add_argument("--session-ttl", type=float, default=60.0, help="idle seconds before a session is evicted")
    p.add_argument("--max-session-age", type=float, default=3600.0, help="seconds before any session is evicted")
    p.add_argument("--max-message-mb", type=float, default=4.0)
    p.add_argument("--no-batching", action="store_true", help="serve pushes one at a time")
    p.add_argument("--max-batch", type=int, default=32)
    p.add_argument("--max-wait-ms", type=float, default=2.0, help="longest wait to fill a batch")
    p.add_argument("--token", default=None, help="require this bearer token (or env TACFORCING_TOKEN)")
    p.add_argument("--tls-cert", type=Path)
    p.add_argument("--tls-key", type=Path)
    p.add_argument("--tls-client-ca", type=Path, help="require client certificates signed by this CA (mTLS)")
    p.add_argument("--zmq-curve-key", type=Path, help="server CURVE secret-key certificate file")
    p.add_argument("--zmq-curve-clients", type=Path, help="folder of allowed client CURVE public-key files")
    p.add_argument("--no-reflection", action="store_true")
    p.add_argument("--drain-seconds", type=float, default=2.0)
    p.add_argument("--torch-threads", type=int, default=0, help="torch intra-op threads (0 = torch's default)")
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(func=_serve)


def register_bench(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="serving latency and capacity on loopback")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    p.add_argument("--config", choices=("tiny", "default"), default="default")
    p.add_argument("--rounds", type=int, default=400, help="round trips per transport")
    p.add_argument("--budget-ms", type=float, default=50.0, help="p99 next-block budget for capacity")
    p.add_argument("--level-seconds", type=float, default=4.0, help="run time of each sustained-load level")
    p.add_argument("--max-level", type=int, default=64, help="largest number of sessions tried")
    p.set_defaults(func=_bench)


def _serve(args: argparse.Namespace) -> int:
    from tacforcing.server.serving.serve_main import serve

    return serve(args)


def _bench(args: argparse.Namespace) -> int:
    from tacforcing.server.benchmarks.serving.main import run_bench

    return run_bench(args)
