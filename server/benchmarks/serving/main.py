"""`tacforcing bench serve`: the transports' floors and our serving paths, side by side in one run.

For one payload (the benchmark's PushTactile): bare echo servers of each transport (raw TCP, pyzmq
ROUTER + msgpack, grpcio unary and bidirectional stream); our ZeroMQ and gRPC paths with a no-op
model (the serving cost itself), alone and with 1, 8 and 32 idle sessions open, interleaved with
the floors (:mod:`.side_by_side`); the same paths with
the real model (round trip − the server's model time); the no-op paths again with the server's
Rerun recording on (``--rerun-save`` to a temporary file; ``--no-rerun-cost`` skips it); sustained
sessions at 6 Hz under p99 budgets with batching on and off (two servers taking turns at each level, each level repeated, medians); the
stall of 16 robots at once.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import sys
import tempfile
import time
from typing import Any

import numpy as np

from tacforcing.client.grpc_transport import GrpcTransport
from tacforcing.client.transports import open_transport
from tacforcing.client.zmq_transport import ZmqTransport
from tacforcing.server.benchmarks.options import CAPACITY_BUDGETS_MS, BenchServeOptions
from tacforcing.server.benchmarks.serving import (
    capacity,
    fleet,
    latency,
    model_gain,
    procs,
    side_by_side,
    sustained,
)


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _inputs(config_name: str) -> tuple[dict, np.ndarray, dict]:
    from tacforcing.server.model import ModelConfig, fake_observation, tiny_config

    cfg = tiny_config() if config_name == "tiny" else ModelConfig()
    obs, tactile = fake_observation(cfg, np.random.default_rng(0))
    shape = {
        "K": cfg.num_blocks,
        "B": cfg.block_size,
        "S": cfg.steps_per_block,
        "action_dim": cfg.action_dim,
        "tactile_shape": list(tactile.shape),
    }
    return obs, tactile, shape


def _clients(addresses: dict) -> dict:
    """Our paths by name: ZeroMQ, gRPC over the client's default method (the stream), gRPC unary."""
    return {
        "zmq": lambda: open_transport("zmq", addresses["zmq"]),
        "grpc": lambda: open_transport("grpc", addresses["grpc"]),
        "grpc_unary": lambda: GrpcTransport(addresses["grpc"], stream=False),
    }


def _rerun_paths(opt: BenchServeOptions, obs: dict, tactile: np.ndarray) -> dict:
    """Our paths with the no-op model again, the server recording every session to a temporary
    .rrd file (``serve --rerun-save``): the recorder's cost beside ``<path>_p50_us`` of this run."""
    if importlib.util.find_spec("rerun") is None:
        _log("  rerun-sdk not installed (the viz extra): no recording cost measured")
        return {}
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        server = procs.start_server(opt.size, batching=True, noop=True, rerun_save=f"{tmp}/bench.rrd")
        try:
            for name, make in _clients(server.hello).items():  # type: ignore[arg-type]
                client = make()
                out[f"{name}_rerun_p50_us"] = latency.p50(
                    latency.push_round_trips(client, obs, tactile, opt.rounds)[0]
                )
                client.close()
            recorder: dict = server.ask("rerun")  # type: ignore[assignment]
        finally:
            server.close()
    out["rerun_events_written"], out["rerun_events_dropped"] = recorder["written"], recorder["dropped"]
    _log(
        "  with the Rerun recording on: "
        + ", ".join(f"{n} p50 {out[f'{n}_rerun_p50_us']:.0f} us" for n in ("zmq", "grpc", "grpc_unary"))
        + f"; events written {recorder['written']}, dropped {recorder['dropped']}"
    )
    return out


def _model_paths(server: procs.Child, opt: BenchServeOptions, obs: dict, tactile: np.ndarray) -> dict:
    out: dict = {}
    for name, make in _clients(server.hello).items():  # type: ignore[arg-type]
        client = make()
        full, overhead = latency.push_round_trips(client, obs, tactile, opt.rounds)
        client.close()
        f, o = latency.percentiles(full), latency.percentiles(overhead)
        out.update(
            {
                f"{name}_model_overhead_p50_us": o["p50"],
                f"{name}_model_overhead_p99_us": o["p99"],
                f"{name}_model_full_p50_us": f["p50"],
                f"{name}_model_full_p99_us": f["p99"],
            }
        )
    return out


def _memory(server: procs.Child, address: str, obs: dict, tactile: np.ndarray, n: int) -> dict:
    """Server RSS growth over ``n`` open sessions, and the retained state that EndSession frees."""
    client = ZmqTransport(address)
    before = server.ask("rss")
    ids = latency.open_idle(client, obs, tactile, n)
    after = server.ask("rss")
    freed = [client.end_session(s, latency.TIMEOUT_S) for s in ids]
    client.close()
    return {
        "sessions": n,
        "state_bytes_per_session": float(np.mean(freed)),
        "rss_bytes_per_session": (after - before) / n,  # type: ignore[operator]
    }


def _threads(opt: BenchServeOptions) -> int:
    return opt.server_threads or os.cpu_count() or 1


def _model_server(opt: BenchServeOptions, batching: bool) -> procs.Child:
    """A server of the real model, as `serve` runs one: ``server_threads`` torch threads, calls
    under ``parallel_from`` sessions on one of them."""
    return procs.start_server(
        opt.size, batching, _threads(opt), device=opt.device, parallel_from=opt.parallel_from
    )


def _capacity(server: procs.Child, opt: BenchServeOptions, obs: dict, tactile: np.ndarray) -> dict:
    """Sessions at 6 Hz with batching on (``server``) and off (a second server of the same model),
    the two taking turns at every level: ``batching_on``, ``batching_off``, ``capacity_ratio`` (at
    ``budget_ms``) and ``capacity_ratio_by_budget``."""
    budgets = tuple(sorted({*CAPACITY_BUDGETS_MS, opt.budget_ms}))
    off = _model_server(opt, batching=False)
    try:
        addresses = {"batching_on": server.hello["zmq"], "batching_off": off.hello["zmq"]}  # type: ignore[index]
        found = capacity.capacity_side_by_side(
            addresses,
            obs,
            tactile,
            budgets,
            opt.level_seconds,
            opt.max_level,
            _log,
            opt.repeats,
            opt.level_samples,
            {"batching_on": server.process.pid, "batching_off": off.process.pid},
            {"batching_on": _batch_counts(server), "batching_off": _batch_counts(off)},
        )
    finally:
        off.close()
    by_budget = {}
    for key in found["batching_on"]["max_sessions_by_budget"]:
        on, no = (found[name]["max_sessions_by_budget"][key] for name in addresses)
        by_budget[key] = on / no if no else None
    for name in addresses:
        found[name]["max_sessions_under_budget"] = found[name]["max_sessions_by_budget"][f"{opt.budget_ms:g}"]
    on, no = (found[name]["max_sessions_under_budget"] for name in addresses)
    return {
        **found,
        "budget_ms": opt.budget_ms,
        "level_samples": opt.level_samples,
        "capacity_ratio": on / no if no else None,
        "capacity_ratio_by_budget": by_budget,
    }


def _batch_counts(server: procs.Child):  # noqa: ANN202 - () -> (model calls, requests) so far
    return lambda: tuple(server.ask("batch_counts"))  # type: ignore[arg-type]


def _model_gain(server: procs.Child, opt: BenchServeOptions) -> dict:
    """The served model's push of n sessions timed inside the batching server (its threads, the
    sizes in turns), and batching's gain per session at each n: the ceiling of capacity_ratio."""
    step_ms: dict[int, float] = server.ask(("model_step_ms", 2 if opt.quick else 10))  # type: ignore[assignment]
    gain = model_gain.batching_gain(step_ms)
    _log(
        "  the model's own push of n sessions: "
        + ", ".join(f"{n}: {ms:.1f} ms (gain {gain[n]:.2f})" for n, ms in step_ms.items())
    )
    return {
        "model_step_ms_by_sessions": {str(n): ms for n, ms in step_ms.items()},
        "model_batching_gain_by_sessions": {str(n): g for n, g in gain.items()},
    }


def _stall(addresses: list[str], opt: BenchServeOptions, obs: dict, tactile: np.ndarray, prefix: str) -> dict:
    """``stall_robots`` robots at once, each running the real control loop (realtime, 30 Hz) over
    ZeroMQ against ``addresses`` (robot i on replica i mod n): the loop's own stall, its p99 against
    one control tick (medians of ``repeats`` runs), as keys ``<prefix>…``."""
    inputs = (fleet.as_observation(obs), tactile)
    r = fleet.repeated_fleet(addresses, "zmq", opt.stall_robots, opt.stall_seconds, opt.repeats, inputs)
    _log(
        f"  {len(addresses)} server(s): stall p50 {r['stall_p50_ms']:.1f} ms  p99 {r['stall_p99_ms']:.1f} ms  (runs "
        + ", ".join(f"{x['stall_p99_ms']:.1f}" for x in r["runs"])
        + f"); rtt p50 {r['rtt_p50_ms']:.1f} p99 {r['rtt_p99_ms']:.1f} ms (server "
        f"{r['server_p50_ms']:.1f} / {r['server_p99_ms']:.1f}); late {r['late_blocks']}"
        f"/{r['blocks']} blocks, faults {r['faults']}"
    )
    figures = {
        "p99_ms": r["stall_p99_ms"],
        "p50_ms": r["stall_p50_ms"],
        "max_ms": r["stall_max_ms"],
        "p99_ms_runs": [x["stall_p99_ms"] for x in r["runs"]],
        "p50_ms_runs": [x["stall_p50_ms"] for x in r["runs"]],
        "rtt_p99_ms": r["rtt_p99_ms"],
        "rtt_p50_ms": r["rtt_p50_ms"],
        "rtt_p99_ms_runs": [x["rtt_p99_ms"] for x in r["runs"]],
        "rtt_p50_ms_runs": [x["rtt_p50_ms"] for x in r["runs"]],
        "server_p99_ms": r["server_p99_ms"],
        "server_p50_ms": r["server_p50_ms"],
        "blocks": r["blocks"],
        "expected_blocks": r["expected_blocks"],
        "late_blocks": r["late_blocks"],
        "hold_ticks": r["hold_ticks"],
        "faults": r["faults"],
        "rejected": r["rejected"],
        "aborted": r["aborted"],
        "errors": r["errors"],
        "client_cpu_cores": r["client_cpu_cores"],
        "within_tick": r["stall_within_tick"],
    }
    return {f"{prefix}{key}": value for key, value in figures.items()}


def _replica_stall(server: procs.Child, opt: BenchServeOptions, obs: dict, tactile: np.ndarray) -> dict:
    """The same fleet against ``stall_replicas`` server processes of the same model (this one and
    fresh ones of one model thread each; this one's calls under ``parallel_from`` sessions use one
    thread too): what a CPU box serves with one replica per core."""
    extra = [
        procs.start_server(opt.size, batching=True, device=opt.device) for _ in range(opt.stall_replicas - 1)
    ]
    try:
        addresses = [server.hello["zmq"]] + [child.hello["zmq"] for child in extra]  # type: ignore[index]
        return {
            "stall_replicas": opt.stall_replicas,
            **_stall(addresses, opt, obs, tactile, "stall_replicas_"),
        }
    finally:
        for child in extra:
            child.close()


def _ratios(r: dict) -> dict:
    def ratio(a: str, b: str) -> float | None:  # None where a figure was not measured (--idle-levels …)
        return r[a] / r[b] if r.get(a) is not None and r.get(b) else None

    # The no-op paths' ratios to their floors come paired by round from side_by_side; these are
    # the figures measured apart from the floors.
    out = {
        "zmq_model_to_echo": ratio("zmq_model_overhead_p50_us", "zmq_echo_p50_us"),
        "grpc_model_to_echo": ratio("grpc_model_overhead_p50_us", "grpc_stream_echo_p50_us"),
    }
    for name in ("zmq", "grpc"):
        out[f"{name}_idle32_to_alone"] = ratio(f"{name}_idle32_p50_us", f"{name}_p50_us")
        out[f"{name}_rerun_to_off"] = ratio(f"{name}_rerun_p50_us", f"{name}_p50_us")
    return out


NOTES = (
    "loopback, one client process. *_echo_*: bare transports echoing the same PushTactile "
    "(TCP raw bytes; ZeroMQ ROUTER/DEALER + our msgpack codec; grpcio unary / bidi stream + protobuf). "
    "<path>_p50_us: our path with a no-op model (zmq; grpc = the client's default method, the Stream; "
    "grpc_unary); <path>_idle<N>_p50_us: the same with N idle sessions open, <floor>_at_idle<N>_p50_us "
    "the floors of those rounds; floors and no-op paths interleaved (`interleave` rounds, medians of "
    "their p50s, every round's p50 in rounds_p50_us), <path>_to_echo and <path>_idle<N>_to_echo the "
    "medians of each round's ratio of the path to its floor (<path>_to_echo_rounds); <path>_model_*: the real "
    "model, overhead = round trip - server model time; <path>_rerun_p50_us: the no-op paths again with the "
    "server recording every session to a temporary .rrd (--rerun-save). Capacity: batching on and off, two servers taking turns at each level, a level's p99 the median over `repeats` passes over the levels (minutes apart; a pass that stopped below a level counts as over budget there), each run at least `level_seconds` long and long enough for `level_samples` replies (a level's `seconds`), its server_cpu_ms_per_reply and client_cpu_ms_per_reply the CPU time of the server process and of the bench process (the robots) over the level per reply, its mean_batch the sessions per model call of that server's batcher over the level; model_step_ms_by_sessions: the model's push of n sessions timed inside the batching server before the capacity search (n in turns, medians), model_batching_gain_by_sessions = n * step_ms[1] / step_ms[n], the factor by which batching cheapens a session's push, which bounds capacity_ratio; capacity_ratio under budget_ms, capacity_ratio_by_budget under each budget. The real model's two servers run `server_torch_threads` torch threads (OMP_WAIT_POLICY=PASSIVE, as `serve`), a model call over fewer than `parallel_from` sessions on one of them. "
    "stall_*: `stall_robots` synthetic robots (no physics) in this process, each running the real "
    "ControlLoop(realtime=True) at 30 Hz over ZeroMQ for `stall_seconds`; stall = the loop's EpisodeStats.stall_s "
    "(see stall_definition), stall_rtt_* = its rtt_s, pooled over robots; medians of `repeats` runs."
)


def _real_model(opt: Any, obs: dict, tactile: np.ndarray) -> dict:
    """Every figure of the real model's servers: paths, memory, the model's own gain, capacity, stall."""
    _log("our paths, real model ...")
    result: dict = {}
    server = _model_server(opt, batching=True)
    try:
        result.update(_model_paths(server, opt, obs, tactile))
        result["memory"] = _memory(server, server.hello["zmq"], obs, tactile, 20 if opt.quick else 200)  # type: ignore[index]
        _log(
            f"sustained sessions at {sustained.BLOCK_HZ:g} Hz, batching on and off by turns, "
            f"{opt.repeats} passes over the levels:"
        )
        result.update(_model_gain(server, opt))
        result.update(_capacity(server, opt, obs, tactile))
        if opt.stall_robots:
            _log(f"stall of {opt.stall_robots} robots ...")
            result.update(
                {"stall_robots": opt.stall_robots, "stall_seconds": opt.stall_seconds},
                stall_budget_ms=fleet.CONTROL_TICK_MS,
                stall_definition=fleet.STALL_DEFINITION,
            )
            result.update(_stall([server.hello["zmq"]], opt, obs, tactile, "stall_"))  # type: ignore[index]
            if opt.stall_replicas > 1:
                result.update(_replica_stall(server, opt, obs, tactile))
    finally:
        server.close()
    return result


def run_bench(args: BenchServeOptions) -> int:
    opt = args.effective()
    if opt.device != "cpu":  # one line with the fix before any server starts (torch loads only here)
        from tacforcing.server.model.device import check_device

        check_device(opt.device)
    began = time.perf_counter()
    obs, tactile, shape = _inputs(opt.size)
    result: dict = {
        "size": opt.size,
        "quick": opt.quick,
        "model": shape,
        "machine": platform.processor() or platform.machine(),
        "device": opt.device,
        "server_torch_threads": _threads(opt),
        "parallel_from": opt.parallel_from,
        "notes": NOTES,
    }
    _log(f"floors (echo servers) and our paths (no-op model), interleaved {opt.interleave}x ...")
    result.update(side_by_side.measure(opt, obs, tactile, _clients, _log))
    if opt.rerun_cost:
        _log("our paths, no-op model, Rerun recording on ...")
        result.update(_rerun_paths(opt, obs, tactile))
    result.update(_real_model(opt, obs, tactile))
    result["repeats"] = opt.repeats
    result["abnormal_child_exits"] = list(procs.ABNORMAL_EXITS)  # normally []
    result.update(_ratios(result))
    result["seconds"] = time.perf_counter() - began
    text = json.dumps(result, indent=2)
    print(text)
    if opt.json:
        opt.json.write_text(text + "\n")
    return 0
