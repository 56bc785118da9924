"""`tacforcing run`: simulator episodes through a live policy server. Parser only; the episodes are
the client's (:mod:`tacforcing.client.run_main`), played on a :class:`~tacforcing.sim.robot.SimRobot`."""

from __future__ import annotations

import argparse

from tacforcing.client.connection import check_address
from tacforcing.client.options import add_options, options_from
from tacforcing.client.run_options import RunOptions, VizOptions
from tacforcing.client.transports import Security


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run",
        help="run simulator episodes through a live policy server",
        epilog="exit status: 0 every episode ran to its end; 3 every episode ran, some were cut short "
        "(see 'aborted'); 4 the server refused or could not be reached; 2 a mistake in the flags",
    )
    add_options(p, RunOptions)
    add_options(p.add_mutually_exclusive_group(), VizOptions)
    add_options(p, Security)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from tacforcing.client.run_main import run
    from tacforcing.sim.registry import check_task
    from tacforcing.sim.robot import SimRobot

    check_task(args.task)  # before connecting: a misspelt task is the user's to fix (exit 2)
    check_address(args.server)
    security = options_from(args, Security).with_env_token()
    return run(options_from(args, RunOptions), SimRobot, options_from(args, VizOptions), security)
