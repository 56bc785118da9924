"""`tacforcing serve` and `tacforcing bench serve`: parsers only; heavy imports happen when they run."""

from __future__ import annotations

import argparse
from pathlib import Path

from tacforcing.client.options import add_options
from tacforcing.client.protocol import MAX_MESSAGE_BYTES
from tacforcing.server.serving.options import AppOptions, GrpcOptions, ZmqOptions

MODEL_SIZES = ("tiny", "default")  # tiny_config() or ModelConfig()


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="run the policy server (gRPC + ZeroMQ)")
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--checkpoint",
        type=Path,
        help="checkpoint folder (model.safetensors + config.json + ...); default: the shipped demo one",
    )
    src.add_argument(
        "--random-init", action="store_true", help="serve an untrained model (tests, benchmarks)"
    )
    p.add_argument(
        "--size", choices=MODEL_SIZES, default=MODEL_SIZES[-1], help="model size for --random-init"
    )
    p.add_argument("--mode", default=None, help="ablation mode for --random-init (default: the config's)")
    p.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    p.add_argument("--host", default=GrpcOptions.host, help="address to bind (0.0.0.0 for every interface)")
    p.add_argument(
        "--grpc-port", type=int, default=GrpcOptions.port, help="gRPC port (0 = any free; -1 = off)"
    )
    p.add_argument(
        "--zmq-port", type=int, default=ZmqOptions.port, help="ZeroMQ port (0 = any free; -1 = off)"
    )
    add_options(p, AppOptions, skip=("grpc", "zmq", "max_wait_s", "max_message_bytes"))
    p.add_argument("--max-message-mb", type=float, default=MAX_MESSAGE_BYTES / (1 << 20))
    p.add_argument(
        "--max-wait-ms", type=float, default=AppOptions.max_wait_s * 1e3, help="longest wait to fill a batch"
    )
    p.add_argument("--token", default=None, help="require this bearer token (or env TACFORCING_TOKEN)")
    p.add_argument("--tls-cert", type=Path)
    p.add_argument("--tls-key", type=Path)
    p.add_argument("--tls-client-ca", type=Path, help="require client certificates signed by this CA (mTLS)")
    p.add_argument("--zmq-curve-key", type=Path, help="server CURVE secret-key certificate file")
    p.add_argument("--zmq-curve-clients", type=Path, help="folder of allowed client CURVE public-key files")
    p.add_argument("--no-reflection", action="store_true")
    p.add_argument(
        "--torch-threads", type=int, default=0, help="torch intra-op threads (0 = torch's default)"
    )
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(func=_serve)


def register_bench(subparsers: argparse._SubParsersAction) -> None:
    from tacforcing.server.benchmarks.serving.options import ServeBenchOptions

    p = subparsers.add_parser("serve", help="serving floors, latency and capacity on loopback")
    add_options(p, ServeBenchOptions)
    p.set_defaults(func=_bench)


def _serve(args: argparse.Namespace) -> int:
    from tacforcing.server.serving.serve_main import serve

    return serve(args)


def _bench(args: argparse.Namespace) -> int:
    from tacforcing.server.benchmarks.serving.main import run_bench

    return run_bench(args)
