"""The `tacforcing` console command.

Subcommands are discovered from the ``tacforcing.commands`` entry-point group, so this module (which
ships with the light client install) never imports server or simulator code by name. Each entry point
names a light function ``register(subparsers)`` that adds its parser; heavy modules (torch, mujoco) are
imported only inside the command that runs.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import NoReturn

from tacforcing.client import __version__
from tacforcing.client.errors import USAGE_EXIT, UsageError, extra_for


def _load_group(group: str) -> list:
    return sorted(entry_points(group=group), key=lambda ep: ep.name)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a mistake is one line (no usage block): what is wrong and where help is.

    Subparsers inherit the class (``add_subparsers`` builds them with ``type(self)``)."""

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE_EXIT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser(
    group: str = "tacforcing.commands", prog: str = "tacforcing", only: str | None = None
) -> argparse.ArgumentParser:
    """Build the parser with every registered subcommand of ``group`` (or just ``only``, when one is
    registered under that name: a command starts without importing every other command's options)."""
    parser = OneLineParser(
        prog=prog,
        description="TacForcing: streaming tactile action generation — server, robot client, simulator.",
    )
    parser.add_argument("--version", action="version", version=f"tacforcing {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    register_plugins(subparsers, group, only)
    return parser


def register_plugins(subparsers: argparse._SubParsersAction, group: str, only: str | None = None) -> None:
    """Add every plugin of ``group`` (just ``only`` if one has that name); one that cannot load
    becomes a command that explains why."""
    plugins = _load_group(group)
    if any(ep.name == only for ep in plugins):
        plugins = [ep for ep in plugins if ep.name == only]
    for ep in plugins:
        try:
            register = ep.load()
        except Exception as exc:  # a broken or half-installed plugin must not take the CLI down
            _register_unavailable(subparsers, ep.name, exc)
            continue
        register(subparsers)


def _register_unavailable(subparsers: argparse._SubParsersAction, name: str, exc: Exception) -> None:
    reason = missing_extra(exc) if isinstance(exc, ModuleNotFoundError) else f"{type(exc).__name__}: {exc}"
    parser = subparsers.add_parser(name, help=f"(unavailable: {reason})", add_help=False)
    parser.add_argument("rest", nargs=argparse.REMAINDER)

    def explain(_args: argparse.Namespace) -> int:
        print(f"tacforcing {name} is unavailable here: {reason}", file=sys.stderr)
        return USAGE_EXIT

    parser.set_defaults(func=explain)


def missing_extra(exc: ModuleNotFoundError) -> str:
    """``missing 'torch': pip install 'tacforcing[server]'`` — the extra that brings the module."""
    extra = extra_for(exc.name)
    fix = f"pip install 'tacforcing[{extra}]'" if extra else "pip install 'tacforcing[all]'"
    return f"missing module {exc.name!r}: {fix}"


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(only=words[0] if words else None)  # "serve ...": serve's parser alone
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a mistake (2): a status, not an exception
        return exc.code if isinstance(exc.code, int) else USAGE_EXIT
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:  # a wrong name, path, port or device: the message says what to do
        print(f"tacforcing {args.command}: {exc}", file=sys.stderr)
        return USAGE_EXIT
    except ModuleNotFoundError as exc:  # an extra is missing on this machine
        if exc.name is None or extra_for(exc.name) is None and exc.name.startswith("tacforcing"):
            raise  # our own code is broken: that is a bug, keep its traceback
        print(f"tacforcing {args.command}: {missing_extra(exc)}", file=sys.stderr)
        return USAGE_EXIT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
