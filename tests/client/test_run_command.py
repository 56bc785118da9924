"""`tacforcing run` against a live in-process server: per-episode lines, a JSON summary, a recording."""

from __future__ import annotations

import dataclasses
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


def test_an_outage_across_an_episode_boundary_keeps_the_summary(make_app, tmp_path, capsys):
    # Defect 6 of the audit: the run exited with code 4 and no --json of the finished episodes.
    from tacforcing.client import loop

    served = make_app()
    out = tmp_path / "summary.json"
    addr = address(served, "zmq")
    real_run = loop.ControlLoop.run
    calls = {"n": 0}

    def run_then_die(self):
        calls["n"] += 1
        if calls["n"] == 2:  # the server goes between episode 0 and episode 1, for good
            served.drain()
            self.opt = dataclasses.replace(self.opt, recover_timeout_s=0.5)
        return real_run(self)

    loop.ControlLoop.run = run_then_die
    try:
        rc = main(
            [
                "run",
                "--task",
                "lift_can",
                "--server",
                addr,
                "--transport",
                "zmq",
                "--episodes",
                "3",
                "--max-steps",
                "6",
                "--image-size",
                str(IMAGE),
                "--json",
                str(out),
            ]
        )
    finally:
        loop.ControlLoop.run = real_run
    assert rc == 4
    summary = json.loads(out.read_text())
    assert summary["episodes"] == 2 and summary["interrupted"] == 1
    first, second = summary["per_episode"]
    assert first["interrupted"] is None and first["steps"] == 6
    assert second["interrupted"] and second["reconnects"] == 0 and second["reconnect_attempts"] >= 1
