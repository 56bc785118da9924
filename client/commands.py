"""`tacforcing run`: simulator episodes through a live policy server. Parser only; the work is in
:mod:`tacforcing.client.run_main` (which imports the simulator when it runs)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tacforcing.client.transports import DEFAULT_TRANSPORT, TRANSPORTS


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("run", help="run simulator episodes through a live policy server")
    p.add_argument("--task", required=True, help="simulator task, e.g. lift_can")
    p.add_argument("--server", required=True, help="HOST:PORT of the server's gRPC or ZeroMQ endpoint")
    p.add_argument("--transport", choices=sorted(TRANSPORTS), default=DEFAULT_TRANSPORT)
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="episode i resets the simulator with seed+i")
    p.add_argument(
        "--image-size",
        type=int,
        default=None,
        help="camera size (default: what the server's model declares); must match it",
    )
    p.add_argument("--max-steps", type=int, default=None, help="cap on control ticks per episode")
    p.add_argument("--realtime", action="store_true", help="pace the loop at the control rate (30 Hz)")
    p.add_argument("--timeout", type=float, default=1.0, help="deadline of one request attempt, seconds")
    p.add_argument("--budget", type=float, default=2.0, help="all retries of one request, seconds")
    p.add_argument("--jpeg", action="store_true", help="send camera frames as JPEG (needs OpenCV)")
    viz = p.add_mutually_exclusive_group()
    viz.add_argument("--rerun", metavar="FILE.rrd", help="record the session to a Rerun file")
    viz.add_argument(
        "--rerun-connect",
        metavar="URL",
        help="stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy",
    )
    viz.add_argument("--rerun-serve", metavar="PORT", type=int, help="serve the session on 127.0.0.1:PORT")
    p.add_argument("--token", default=None, help="bearer token (or env TACFORCING_TOKEN)")
    p.add_argument("--tls-ca", type=Path, help="gRPC over TLS, trusting this CA certificate")
    p.add_argument("--tls-cert", type=Path, help="client certificate (mutual TLS)")
    p.add_argument("--tls-key", type=Path, help="client key (mutual TLS)")
    p.add_argument("--curve-server-cert", type=Path, help="ZeroMQ CURVE: the server's public certificate")
    p.add_argument("--curve-client-cert", type=Path, help="ZeroMQ CURVE: this client's secret certificate")
    p.add_argument("--json", type=Path, default=None, help="also write the summary here")
    p.add_argument("--log-level", default="WARNING")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from tacforcing.client.run_main import run

    return run(args)
