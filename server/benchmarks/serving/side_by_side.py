"""The transports' bare echoes and our no-op paths, interleaved: at each idle level (0 = none, then
each of ``--idle-levels`` idle sessions open beside the measured one), ``--interleave`` rounds in
which every floor and every path runs ``--rounds`` round trips in turn. Each figure is the median of
its rounds' p50s, and each ratio of a path to its floor the median of the rounds' own ratios (the
path's p50 over the floor's p50 of the same round, seconds apart), so a floor and the path judged
against it saw the same machine: a shared machine drifts by tens of percent within a minute, and the
ratio of two medians taken over a minute drifts with it.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

import numpy as np

from tacforcing.server.benchmarks.options import BenchServeOptions
from tacforcing.server.benchmarks.serving import echo, latency, procs

Log = Callable[[str], None]
# Our no-op path -> the bare echo of its transport it is judged against.
FLOOR_OF = {"zmq": "zmq_echo", "grpc": "grpc_stream_echo", "grpc_unary": "grpc_unary_echo"}


def _floor_runs(ports: dict, tactile: np.ndarray, rounds: int) -> dict[str, Callable[[], float]]:
    """One p50 of each bare echo, by its JSON name (without ``_p50_us``)."""
    proto = latency.push_proto(tactile)
    payload, request = proto.SerializeToString(), latency.push_map(tactile)
    return {
        "tcp": lambda: latency.p50(echo.tcp_round_trips(ports["tcp"], payload, rounds)),
        "zmq_echo": lambda: latency.p50(echo.zmq_round_trips(ports["zmq"], request, rounds)),
        "grpc_unary_echo": lambda: latency.p50(echo.grpc_unary_round_trips(ports["grpc"], proto, rounds)),
        "grpc_stream_echo": lambda: latency.p50(echo.grpc_stream_round_trips(ports["grpc"], proto, rounds)),
    }


def measure(
    opt: BenchServeOptions,
    obs: dict,
    tactile: np.ndarray,
    clients_for: Callable[[dict], dict[str, Callable]],
    log: Log,
) -> dict:
    """Floors and no-op paths, interleaved at each idle level. Keys: ``<floor>_p50_us`` and
    ``<path>_p50_us`` with nothing idle; ``<path>_idle<N>_p50_us`` and ``<floor>_at_idle<N>_p50_us``
    (the floors measured in the same rounds) with N idle sessions open. ``clients_for(addresses)``:
    a maker of a client per path name."""
    child = procs.start_echo()
    server = procs.start_server(opt.size, batching=True, noop=True)
    samples: dict[str, list[float]] = defaultdict(list)
    try:
        floors = _floor_runs(child.hello, tactile, opt.rounds)  # type: ignore[arg-type]
        makers = clients_for(server.hello)  # type: ignore[arg-type]
        ours = {name: make() for name, make in makers.items()}
        idler, idle = makers["zmq"](), []
        for level in (0, *opt.idle):
            idle += latency.open_idle(idler, obs, tactile, level - len(idle))
            suffix = f"_idle{level}" if level else ""
            for _ in range(opt.interleave):
                for name, run in floors.items():
                    samples[f"{name}_at_idle{level}" if level else name].append(run())
                for name, client in ours.items():
                    full = latency.push_round_trips(client, obs, tactile, opt.rounds)[0]
                    samples[f"{name}{suffix}"].append(latency.p50(full))
            log(
                f"  {level:2d} idle: "
                + ", ".join(f"{n} {np.median(samples[n + suffix]):.0f} us" for n in ours)
            )
        latency.end_all(idler, idle)
        for client in (*ours.values(), idler):
            client.close()
    finally:
        server.close()
        child.close()
    out: dict = {f"{key}_p50_us": float(np.median(values)) for key, values in samples.items()}
    out.update(paired_ratios(samples, (0, *opt.idle)))
    out["rounds_p50_us"] = {key: [round(v, 1) for v in values] for key, values in samples.items()}
    out["payload_bytes"] = len(latency.push_proto(tactile).SerializeToString())
    out["interleave"] = opt.interleave
    return out


def paired_ratios(samples: dict[str, list[float]], levels: tuple[int, ...]) -> dict[str, float | list[float]]:
    """``<path>_to_echo`` (no idle sessions) and ``<path>_idle<N>_to_echo``: the median over rounds
    of the path's p50 over its floor's p50 in the same round; ``<path>_to_echo_rounds``: each
    round's ratio, nothing idle."""
    out: dict = {}
    for path, floor in FLOOR_OF.items():
        for level in levels:
            ours = samples.get(f"{path}_idle{level}" if level else path)
            base = samples.get(f"{floor}_at_idle{level}" if level else floor)
            if not ours or not base:
                continue
            ratios = [a / b for a, b in zip(ours, base, strict=True)]
            out[f"{path}_idle{level}_to_echo" if level else f"{path}_to_echo"] = float(np.median(ratios))
            if not level:
                out[f"{path}_to_echo_rounds"] = [round(r, 3) for r in ratios]
    return out
