"""Every subcommand's --help works, and every flag the documentation shows exists on its command."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from tacforcing.client.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
DOCS = (
    "README.md",
    "client/README.md",
    "sim_robot/README.md",
    "deploy/README.md",
    "deploy/tacforcing-server.service",
    *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md")),
)
# `tacforcing CMD …` (also .venv/bin/tacforcing; `bench a\|b` = both), up to the next command, a
# backtick or the end of the line.
INVOCATION = re.compile(
    r"(?<![\w.-])tacforcing ((?:bench )?[a-z]+(?:\\\|[a-z]+)*)\b([^`\n]*?)(?=`|$|(?<![\w.-])tacforcing [a-z])",
    re.M,
)
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def commands() -> dict[str, argparse.ArgumentParser]:
    """Every runnable command by its words: "run", "bench sim", …"""
    found = {}
    for name, sub in _subparsers(build_parser()).items():
        found[name] = sub
        found.update({f"{name} {inner}": p for inner, p in _subparsers(sub).items()})
    return found


def flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


def documented() -> list[tuple[str, str, str]]:
    """(file, command, flag) for every flag shown after `tacforcing CMD` in the documentation."""
    known, out = commands(), []
    for doc in DOCS:
        for m in INVOCATION.finditer((ROOT / doc).read_text()):
            first, *others = m.group(1).split("\\|")
            prefix = "bench " if first.startswith("bench ") else ""
            for cmd in [first, *(prefix + o for o in others)]:
                if cmd in known:
                    out += [(doc, cmd, f) for f in FLAG.findall(m.group(2))]
    return out


def test_every_command_is_registered_and_available():
    names = set(commands())
    assert {"run", "collect", "train", "eval", "demo", "serve", "bench"} <= names
    assert {"bench model", "bench train", "bench serve", "bench sim"} <= names
    unavailable = [
        n for n, p in commands().items() if "unavailable" in (p.description or "") or not p.add_help
    ]
    assert not unavailable


@pytest.mark.parametrize("command", sorted(commands()))
def test_help_works(command, capsys):
    assert main([*command.split(), "--help"]) == 0  # argparse's exit, as a return status
    assert f"tacforcing {command}" in capsys.readouterr().out


def test_documented_flags_exist():
    shown = documented()
    assert len(shown) > 40  # the scan finds the READMEs' examples
    known = commands()
    missing = [(doc, cmd, flag) for doc, cmd, flag in shown if flag not in flags(known[cmd])]
    assert not missing


# Flags that outside users and scripts rely on (READMEs, experiments/ablation.sh, compose): renaming one is
# a breaking change, so it must show up here.
STABLE = {
    "run": "--task --server --transport --episodes --seed --image-size --max-steps --realtime --timeout "
    "--budget --jpeg --rerun --rerun-connect --rerun-serve --token --tls-ca --tls-cert --tls-key "
    "--curve-server-cert --curve-client-cert --json --log-level",
    "collect": "--task --episodes --out --seed --image-size",
    "train": "--data --out --mode --preset --num-blocks --block-size --steps-per-block --window "
    "--strict-isolation --start-stride --progress-power --steps --batch-size --seed --device",
    "eval": "--checkpoint --task --episodes --transport --seed0 --steps-per-block --json --device",
    "demo": "--checkpoint --task --episodes --transport --rerun --device",
    "serve": "--checkpoint --random-init --size --mode --device --host --grpc-port --zmq-port "
    "--max-message-mb --max-wait-ms --token --tls-cert --tls-key --tls-client-ca --zmq-curve-key "
    "--zmq-curve-clients --no-reflection --torch-threads --log-level --max-sessions --session-ttl "
    "--max-session-age --no-batching --max-batch --drain-seconds --grace-s --metrics-port --log-format "
    "--rerun-save --rerun-connect",
    "bench model": "--json --device --mode --repeats",
    "bench train": "--json --steps --batch-size --image-size --preset --checkpoint --eval-episodes",
    "bench serve": "--json --size --rounds --budget-ms --level-seconds --max-level",
    "bench sim": "--json --task --image-size",
}


@pytest.mark.parametrize("command", sorted(STABLE))
def test_stable_flags_exist(command):
    assert set(STABLE[command].split()) <= flags(commands()[command])


def test_eval_seeds_default_past_the_demonstrations():
    from tacforcing.server.evaluation.options import EVAL_SEED0

    args = build_parser().parse_args(["eval", "--checkpoint", "x"])
    assert args.seed0 == EVAL_SEED0 and args.episodes > 0
