"""`tacforcing bench serve --quick` runs end to end and writes every figure the README reports."""

from __future__ import annotations

import argparse
import importlib.util
import json
import os

import pytest

from tacforcing.server.benchmarks.serving import procs, side_by_side
from tacforcing.server.commands import register_bench_serve

KEYS = (
    "tcp_p50_us",
    "zmq_echo_p50_us",
    "grpc_unary_echo_p50_us",
    "grpc_stream_echo_p50_us",
    "zmq_p50_us",
    "grpc_p50_us",
    "zmq_idle32_p50_us",
    "grpc_idle32_p50_us",
    "capacity_ratio",
    "zmq_to_echo",
    "zmq_idle32_to_echo",
    "grpc_idle32_to_echo",
    "zmq_echo_at_idle32_p50_us",
    "grpc_to_echo",
    "grpc_unary_to_echo",
)
# the control loop's own stall (server/benchmarks/serving/fleet.py): 0 when every reply came in time
STALL_KEYS = (
    "stall_robots",
    "stall_p99_ms",
    "stall_p50_ms",
    "stall_max_ms",
    "stall_rtt_p99_ms",
    "stall_rtt_p50_ms",
    "stall_blocks",
    "stall_late_blocks",
    "stall_hold_ticks",
    "stall_faults",
    "stall_budget_ms",
)
RERUN_KEYS = ("zmq_rerun_p50_us", "grpc_rerun_p50_us", "zmq_rerun_to_off")  # with the viz extra


def _strict(name: str) -> None:
    raise AssertionError(f"{name} in the bench JSON")


def test_quick_bench_writes_every_key(tmp_path):
    parser = argparse.ArgumentParser()
    register_bench_serve(parser.add_subparsers())
    out = tmp_path / "serve.json"
    args = parser.parse_args(
        ["serve", "--quick", "--json", str(out), "--max-level", "1", "--stall-robots", "2"]
    )
    assert args.func(args) == 0
    result = json.loads(out.read_text(), parse_constant=_strict)  # standard JSON: no NaN, no Infinity
    keys = KEYS + (RERUN_KEYS if importlib.util.find_spec("rerun") else ())
    missing = [k for k in keys if k not in result]
    assert not missing
    assert all(result[k] > 0 for k in keys if k != "capacity_ratio")
    # batching on and off measured by turns, each level repeated, capacities under every budget
    for name in ("batching_on", "batching_off"):
        assert result[name]["levels"][0]["repeats"] >= 3
        # the server process and the robots' side both spent CPU on every reply
        assert result[name]["levels"][0]["server_cpu_ms_per_reply"] > 0
        assert result[name]["levels"][0]["client_cpu_ms_per_reply"] > 0
        assert set(result[name]["max_sessions_by_budget"]) == set(result["capacity_ratio_by_budget"])
    # sessions per model call: exactly one without batching (a lone session: one with it too)
    assert [lv["mean_batch"] for lv in result["batching_off"]["levels"]] == [1.0]
    assert result["batching_on"]["levels"][0]["mean_batch"] == 1.0
    # the model's own push of n sessions, timed in the batching server: gain 1 at one session
    assert list(result["model_step_ms_by_sessions"]) == ["1", "2", "4", "8", "16"]
    assert all(ms > 0 for ms in result["model_step_ms_by_sessions"].values())
    assert result["model_batching_gain_by_sessions"]["1"] == 1.0
    assert f"{result['budget_ms']:g}" in result["capacity_ratio_by_budget"]
    assert not [k for k in STALL_KEYS + ("stall_within_tick", "stall_definition") if k not in result]
    assert all(result[k] >= 0 for k in STALL_KEYS)
    assert result["stall_robots"] == 2 and result["stall_blocks"] > 0 and result["stall_faults"] == 0
    assert len(result["stall_p99_ms_runs"]) == result["repeats"]
    # the same fleet against two server processes, robot i on replica i mod 2
    assert result["stall_replicas"] == 2 and result["stall_replicas_blocks"] > 0
    assert result["stall_replicas_faults"] == 0 and result["stall_replicas_p99_ms"] >= 0
    assert result["stall_rtt_p99_ms"] >= result["stall_p99_ms"]
    assert "ControlLoop(realtime=True)" in result["stall_definition"]
    assert isinstance(result["abnormal_child_exits"], list)  # children that did not exit cleanly
    # each ratio to a floor is paired by round: the median of the rounds' own ratios
    rounds = result["rounds_p50_us"]
    assert len(rounds["zmq"]) == len(rounds["zmq_echo"]) == result["interleave"]
    # (the JSON keeps each p50 to 0.1 us and each ratio to 0.001: equal within that rounding)
    assert result["zmq_to_echo_rounds"] == pytest.approx(
        [a / b for a, b in zip(rounds["zmq"], rounds["zmq_echo"], strict=True)], abs=0.01
    )


def test_a_ratio_to_its_floor_is_the_median_of_the_rounds_own_ratios():
    # a slow spell of the floor alone in round 2 must not move the ratio: the ratio of the
    # medians would say 150 / 100 = 1.5, the rounds say 1.5, 1.1, 1.4
    samples = {"zmq": [150.0, 330.0, 140.0], "zmq_echo": [100.0, 300.0, 100.0]}
    samples |= {"zmq_idle32": [120.0, 120.0, 130.0], "zmq_echo_at_idle32": [100.0, 100.0, 100.0]}
    ratios = side_by_side.paired_ratios(samples, (0, 32))
    assert ratios["zmq_to_echo"] == 1.4
    assert ratios["zmq_to_echo_rounds"] == [1.5, 1.1, 1.4]
    assert ratios["zmq_idle32_to_echo"] == 1.2
    assert "grpc_to_echo" not in ratios  # not measured: not reported


def _exits_with_3(conn) -> None:  # noqa: ANN001 - a bench child: hello, then stop, then a bad exit
    conn.send("hello")
    conn.recv()
    conn.send("stopped")
    os._exit(3)


def test_a_bench_child_that_exits_badly_is_reported(monkeypatch):
    monkeypatch.setattr(procs, "ABNORMAL_EXITS", [])
    child = procs.spawn(_exits_with_3, what="test child")
    assert child.hello == "hello"
    child.close()
    assert procs.ABNORMAL_EXITS == ["test child: exit code 3"]
