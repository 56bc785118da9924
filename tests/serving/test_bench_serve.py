"""`tacforcing bench serve --quick` runs end to end and writes every figure the README reports."""

from __future__ import annotations

import argparse
import importlib.util
import json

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
    "grpc_to_echo",
    "grpc_unary_to_echo",
    "stall_p99_ms",
)
RERUN_KEYS = ("zmq_rerun_p50_us", "grpc_rerun_p50_us", "zmq_rerun_to_off")  # with the viz extra


def test_quick_bench_writes_every_key(tmp_path):
    parser = argparse.ArgumentParser()
    register_bench_serve(parser.add_subparsers())
    out = tmp_path / "serve.json"
    args = parser.parse_args(
        ["serve", "--quick", "--json", str(out), "--max-level", "1", "--stall-robots", "2"]
    )
    assert args.func(args) == 0
    result = json.loads(out.read_text())
    keys = KEYS + (RERUN_KEYS if importlib.util.find_spec("rerun") else ())
    missing = [k for k in keys if k not in result]
    assert not missing
    assert all(result[k] > 0 for k in keys if k != "capacity_ratio")
    assert result["batching_on"]["levels"][0]["repeats"] >= 3
