"""`tacforcing bench serve`: transport round trips, sustained-session capacity, memory per session."""

from __future__ import annotations

import json
import platform
import sys
import time

import numpy as np

from tacforcing.client.transports import TRANSPORTS, open_transport
from tacforcing.client.zmq_transport import ZmqTransport
from tacforcing.server.benchmarks.options import BenchServeOptions
from tacforcing.server.benchmarks.serving import latency, procs, sustained


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _inputs(config_name: str) -> tuple[dict, np.ndarray, dict]:
    from tacforcing.server.model import ModelConfig, fake_observation, tiny_config

    cfg = tiny_config() if config_name == "tiny" else ModelConfig()
    obs, tactile = fake_observation(cfg, np.random.default_rng(0))
    return (
        obs,
        tactile,
        {
            "K": cfg.num_blocks,
            "B": cfg.block_size,
            "S": cfg.steps_per_block,
            "action_dim": cfg.action_dim,
            "tactile_shape": list(tactile.shape),
        },
    )


def _transports(args: BenchServeOptions, obs: dict, tactile: np.ndarray) -> dict:
    out: dict = {}
    echo = procs.start_echo()
    payload = latency.push_payload(tactile)
    floor = latency.percentiles(latency.tcp_round_trips(echo.hello, payload, args.rounds))
    echo.process.terminate()
    out.update(tcp_p50_us=floor["p50"], tcp_p99_us=floor["p99"], payload_bytes=len(payload))
    server = procs.start_server(args.size, batching=True)
    try:
        addresses = server.hello
        for name in TRANSPORTS:
            client = open_transport(name, addresses[name])
            full, overhead = latency.push_round_trips(client, obs, tactile, args.rounds)
            f, o = latency.percentiles(full), latency.percentiles(overhead)
            out.update(
                {
                    f"{name}_p50_us": o["p50"],
                    f"{name}_p99_us": o["p99"],
                    f"{name}_full_p50_us": f["p50"],
                    f"{name}_full_p99_us": f["p99"],
                }
            )
            client.close()
        out["memory"] = _memory(server, addresses["zmq"], obs, tactile)
    finally:
        server.close()
    return out


def _memory(server: procs.Child, address: str, obs: dict, tactile: np.ndarray, n: int = 200) -> dict:
    """Server RSS growth over ``n`` open sessions, and the retained state that EndSession frees."""
    client = ZmqTransport(address)
    before = server.ask("rss")
    ids = [latency.start(client, obs, tactile, 1, seed=i).session_id for i in range(n)]
    after = server.ask("rss")
    freed = [client.end_session(s, latency.TIMEOUT_S) for s in ids]
    client.close()
    return {
        "sessions": n,
        "state_bytes_per_session": float(np.mean(freed)),
        "rss_bytes_per_session": (after - before) / n,
    }


def _capacity(args: BenchServeOptions, obs: dict, tactile: np.ndarray, batching: bool) -> dict:
    _log(f"sustained sessions at {sustained.BLOCK_HZ:g} Hz, batching {'on' if batching else 'off'}:")
    server = procs.start_server(args.size, batching=batching)
    try:
        return sustained.capacity(
            server.hello["zmq"], obs, tactile, args.budget_ms, args.level_seconds, args.max_level, _log
        )
    finally:
        server.close()


def run_bench(args: BenchServeOptions) -> int:
    began = time.perf_counter()
    obs, tactile, shape = _inputs(args.size)
    result: dict = {
        "size": args.size,
        "model": shape,
        "machine": platform.processor() or platform.machine(),
        "server_torch_threads": 1,
        "transport_clients": "loopback, one session",
        "notes": "<transport>_p50_us = round trip minus the server's model compute (serving + "
        "transport overhead); <transport>_full_* include the model step. Sustained load "
        "uses ZeroMQ clients in one process.",
    }
    _log("round trips ...")
    result.update(_transports(args, obs, tactile))
    _log(
        f"  tcp p50 {result['tcp_p50_us']:.0f} us, zmq p50 {result['zmq_p50_us']:.0f} us, "
        f"grpc p50 {result['grpc_p50_us']:.0f} us (model time subtracted)"
    )
    result["budget_ms"] = args.budget_ms
    result["batching_on"] = _capacity(args, obs, tactile, batching=True)
    result["batching_off"] = _capacity(args, obs, tactile, batching=False)
    on, off = (result[k]["max_sessions_under_budget"] for k in ("batching_on", "batching_off"))
    result["capacity_ratio"] = on / off if off else None
    result["seconds"] = time.perf_counter() - began
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0
