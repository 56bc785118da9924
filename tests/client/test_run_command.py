"""`tacforcing run` against a live in-process server: per-episode lines, a JSON summary, a recording."""

from __future__ import annotations

import json

from tacforcing.client.cli import main
from tests.client.conftest import IMAGE, address
from tests.client.rrd import contents


def test_run_command(app, tmp_path, capsys):
    out, rrd = tmp_path / "summary.json", tmp_path / "run.rrd"
    rc = main(
        [
            "run",
            "--task",
            "lift_can",
            "--server",
            address(app, "zmq"),
            "--transport",
            "zmq",
            "--episodes",
            "2",
            "--seed",
            "5",
            "--max-steps",
            "12",
            "--image-size",
            str(IMAGE),
            "--json",
            str(out),
            "--rerun",
            str(rrd),
        ]
    )
    assert rc == 0
    printed = capsys.readouterr().out
    assert "episode 0 seed 5" in printed and "episode 1 seed 6" in printed
    summary = json.loads(out.read_text())
    assert summary["episodes"] == 2 and summary["aborted"] == 0 and not summary["faults"]
    assert summary["stall_ms"]["n"] == 2 * 3 and summary["rtt_ms"]["p50"] > 0
    entities = contents(rrd)[0]  # one tree per episode, named by task and seed
    assert {"/episodes/lift_can/seed_5/cameras/top", "/episodes/lift_can/seed_6/cameras/top"} <= entities


def test_run_command_reports_incompatible_server(app, capsys):
    rc = main(
        [
            "run",
            "--task",
            "lift_can",
            "--server",
            address(app, "grpc"),
            "--episodes",
            "1",
            "--image-size",
            "48",
        ]
    )
    assert rc == 4
    assert "INCOMPATIBLE" in capsys.readouterr().err
