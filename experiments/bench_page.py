"""``docs/benchmarks.md``: model, simulator, training and serving benchmarks, every figure read from
the committed ``tacforcing bench`` records under ``results/``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.record import RESULTS, dated, dated_folder, load, table


def _ms(value: float | None) -> str:
    return "—" if value is None else f"{value:.1f} ms"


def _x(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}×"


def model_section() -> str:
    path, threads = RESULTS / "bench_model.json", RESULTS / "bench_model_threads.json"
    m = load(path)
    rows = [
        ["streaming, per block (S steps on the cached context)", _ms(m["streaming_ms_per_block"])],
        ["re-planning, per block (context + N steps)", _ms(m["replan_ms_per_block"])],
        ["streaming / re-planning (goal ≤ 0.2)", f"{m['streaming_over_replan']:.3f}"],
        ["streaming per block, window w = 1", _ms(m["streaming_ms_per_block_window_1"])],
        ["chunk start", _ms(m["chunk_start_ms"])],
        ["retained state per session", f"{m['state_bytes_per_session']:,} bytes"],
        ["parameters", f"{m['params']['total']:,}"],
    ]
    rows += [
        [f"batch-invariant / batched step, {n} sessions", _x(v["invariant_over_batched"])]
        for n, v in sorted(m["batched_step"].items(), key=lambda kv: int(kv[0]))
    ]
    t = load(threads)
    speed = table(
        ["sessions in one call", "one thread", "all threads", "speed-up"],
        [
            [n, _ms(v["one_thread_ms"]), _ms(v["all_threads_ms"]), _x(v["speedup"])]
            for n, v in sorted(t["threads_step"].items(), key=lambda kv: int(kv[0]))
        ],
    )
    return (
        f"## Model\n\n`tacforcing bench model --repeats 20 --json results/bench_model.json`, {dated(path)} "
        f"(default config, {m['device']}, {m['torch_threads']} torch threads):\n\n"
        + table(["figure", "value"], rows)
        + f"\n\nOne call's intra-op threads (`OMP_WAIT_POLICY=PASSIVE tacforcing bench model --repeats 20 "
        f"--json results/bench_model_threads.json`, {dated(threads)}), which sets `serve --parallel-from`:\n\n"
        + speed
        + beside_section()
    )


def beside_section() -> str:
    """`bench model`'s per-block figures quiet and beside a numpy process, from one run."""
    path = RESULTS / "bench_model_shared_cpu.json"
    m = load(path)
    b, ratio = m["beside_numpy"], m["beside_numpy_over_quiet"]
    keys = [("chunk start", "chunk_start_ms"), ("streaming, per block", "streaming_ms_per_block"),
            ("re-planning, per block", "replan_ms_per_block")]  # fmt: skip
    rows = [[label, _ms(m[k]), _ms(b[k]), _x(ratio[k])] for label, k in keys]
    return (
        f"\n\nBeside a second process (`tacforcing bench model --json results/bench_model_shared_cpu.json`, "
        f"{dated(path)}, {m['torch_threads']} torch thread, OMP_WAIT_POLICY={m['omp_wait_policy']}, numpy's "
        f"BLAS on one thread; the whole bench took {m['bench_s']:.0f} s). The neighbour: {b['neighbour']}; "
        "the same neighbour once made every block 95× slower (two spinning thread pools):\n\n"
        + table(["figure", "quiet", "beside the numpy process", "ratio (goal ≤ 2.5×)"], rows)
    )


SIM_ROWS = [
    (
        "control step, physics only: wall / CPU",
        "control_step_ms_physics_only",
        "control_step_cpu_ms_physics_only",
        " ms",
    ),
    (
        "fingertip sensor per control step: wall / CPU",
        "tactile_ms_per_control_step",
        "tactile_cpu_ms_per_control_step",
        " ms",
    ),
    (
        "physics steps/s, fingertip sensor on / off",
        "physics_steps_per_s_tactile_on",
        "physics_steps_per_s_tactile_off",
        "",
    ),
    (
        "real-time factor, cameras every step / once per chunk",
        "real_time_factor",
        "real_time_factor_render_per_chunk",
        "×",
    ),
]


def _sim_column(f: dict[str, Any]) -> list[str]:
    cells = [f"{f[a]:,} / {f[b]:,}{unit}" for _, a, b, unit in SIM_ROWS]
    return [*cells, f"{f['render_ms_per_frame']} ms", str(f["demos_per_minute"])]


def sim_section() -> str:
    """Both passes of `bench sim`: quiet and beside a second simulator process, with their loads."""
    path = RESULTS / "bench_sim.json"
    s = load(path)
    passes = [("quiet", s["quiet"]), ("beside a second job", s["beside_second_job"])]
    labels = [label for label, *_ in SIM_ROWS] + ["one camera frame", "demonstrations per minute"]
    columns = [_sim_column(f) for _, f in passes]
    rows = [[label, *(c[i] for c in columns)] for i, label in enumerate(labels)]
    rows.append(
        [
            "1-minute load average, before / after",
            *(" / ".join(map(str, f["load_average_1min"])) for _, f in passes),
        ]
    )
    return (
        f"## Simulator\n\n`tacforcing bench sim --json results/bench_sim.json`, {dated(path)} ({s['task']}, "
        f"{s['image_size']} px, {s['cameras']} cameras, {s['cpu_count']} cores; medians over {s['repeats']} "
        f"replays of one expert episode, in wall time and in the bench thread's CPU time, which the other "
        f"jobs' share of the cores does not inflate). The second job: {s['second_job']}.\n\n"
        + table(["figure", *(label for label, _ in passes)], rows)
    )


def train_section() -> str:
    folder = RESULTS / "bench_train"
    rows = [
        [f"`{p.name}`", f"{load(p)['train_samples_per_s']:.0f}", f"{load(p)['eval_episodes_per_min']:.0f}"]
        for p in sorted(folder.glob("*.json"))
    ]
    return (
        f"## Training\n\n`tacforcing bench train --json FILE`, {dated_folder(folder)} (what each file's "
        "conditions were: `results/bench_train/README.md`):\n\n"
        + table(["record", "training samples/s", "evaluation episodes/min"], rows)
    )


PATHS = [
    ("ZeroMQ (ROUTER/DEALER + msgpack)", "zmq", "zmq_echo"),
    ("gRPC Stream", "grpc", "grpc_stream_echo"),
    ("gRPC unary", "grpc_unary", "grpc_unary_echo"),
]


def overhead_table(s: dict[str, Any]) -> str:
    rows = []
    for name, path, echo in PATHS:
        idle = " / ".join(_x(s.get(f"{path}_idle{n}_to_echo")) for n in (1, 8, 32))
        rows.append(
            [
                name,
                f"{s[f'{echo}_p50_us']:.0f} µs",
                f"{s[f'{path}_p50_us']:.0f} µs",
                f"**{_x(s[f'{path}_to_echo'])}**",
                idle,
            ]
        )
    header = [
        "path",
        "bare echo, same payload (p50)",
        "our path, no-op model (p50)",
        "ratio, paired by round (goal ≤ 1.5×)",
        "ratio with 1 / 8 / 32 idle sessions open",
    ]
    return table(header, rows)


def capacity_table(s: dict[str, Any]) -> str:
    budgets = s.get("capacity_ratio_by_budget") or {}
    return table(
        ["p99 round-trip budget (ms)", *budgets],
        [["capacity, batching on / off", *(_x(v) for v in budgets.values())]],
    )


def serve_section() -> str:
    path = RESULTS / "bench_serve.json"
    s = load(path)
    stall = [
        [
            f"{s['stall_robots']} realtime robots, one server: stall p99 / p50 / max",
            f"{_ms(s['stall_p99_ms'])} / {_ms(s['stall_p50_ms'])} / {_ms(s['stall_max_ms'])}",
        ],
        [
            f"the same against {s['stall_replicas']} server processes",
            f"{_ms(s['stall_replicas_p99_ms'])} / {_ms(s['stall_replicas_p50_ms'])} / {_ms(s['stall_replicas_max_ms'])}",
        ],
        [
            "real model, ZeroMQ round trip p50 (server model time included)",
            _ms(s["zmq_model_full_p50_us"] / 1e3),
        ],
        [
            "retained state / server RSS per session",
            f"{s['memory']['state_bytes_per_session']:,.0f} / "
            f"{s['memory']['rss_bytes_per_session']:,.0f} bytes",
        ],
    ]
    return (
        f"## Serving\n\n`tacforcing bench serve --json results/bench_serve.json`, {dated(path)} "
        f"({s['payload_bytes']:,}-byte PushTactile, loopback, {s['device']}). Each ratio is the median over "
        f"{s['interleave']} rounds of our path's p50 over its bare transport's p50 in the same round:\n\n"
        + overhead_table(s)
        + "\n\nCapacity: sessions at 6 blocks/s held within a p99 budget, batching on over off (the two servers "
        "taking turns at every level):\n\n"
        + capacity_table(s)
        + "\n\nLoop stall (from when a block was due until it could be played):\n\n"
        + table(["figure", "value"], stall)
    )


def history_rows(folder: Path) -> list[list[str]]:
    rows = []
    for p in sorted(folder.glob("*.json")):
        s = load(p)
        rows.append(
            [
                f"`{p.stem}`",
                _ms(s.get("zmq_model_full_p50_us", 0) / 1e3),
                f"{s.get('zmq_echo_p50_us', 0):.0f} µs",
                _x(s.get("zmq_to_echo")),
                _x(s.get("grpc_to_echo")),
                _x(s.get("capacity_ratio")),
                f"{_ms(s.get('stall_p99_ms'))} / {_ms(s.get('stall_replicas_p99_ms'))}",
            ]
        )
    return rows


def history_section() -> str:
    folder = RESULTS / "bench_serve_runs"
    header = [
        "run (date and time)",
        "real model round trip p50 (the machine's speed)",
        "ZeroMQ echo p50",
        "ZeroMQ ratio",
        "gRPC Stream ratio",
        "capacity at 50 ms",
        "stall p99, one server / two",
    ]
    return (
        f"## Serving, every run\n\nEach `tacforcing bench serve` run is kept in {dated_folder(folder)}, named "
        "by when it ran; a slower machine shows in the first two columns:\n\n"
        + table(header, history_rows(folder))
    )


def page() -> str:
    head = (
        "# Benchmarks\n\nGenerated by `python -m experiments.pages` from the committed `tacforcing bench` "
        "records under `results/`; edit the generator, not this page. Every run shared a 2-core CPU with "
        "other jobs: read the figures as lower bounds."
    )
    sections = [head, model_section(), serve_section(), history_section(), sim_section(), train_section()]
    return "\n\n".join(sections) + "\n"
