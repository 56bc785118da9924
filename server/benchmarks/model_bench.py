"""`tacforcing bench model`: server-side compute per block, streaming vs re-planning, side by side."""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from tacforcing.server.benchmarks.options import BenchModelOptions
from tacforcing.server.model import (
    ModelConfig,
    StreamState,
    TacForcingPolicy,
    fake_observation,
    random_policy,
)

BATCHES = (1, 4, 16, 32)  # sessions per cross-session push in the batch-invariance comparison


def _median_ms(fn: Callable[[], object], repeats: int, device: torch.device) -> float:
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def _replan(policy: TacForcingPolicy, obs: dict, touch: np.ndarray) -> torch.Tensor:
    """What a non-streaming server does for every block: context from scratch + all N steps."""
    model = policy.model
    ctx = policy.context_inputs([obs])
    noise = policy.initial_noise([0])
    state = StreamState(
        noise,
        torch.zeros(1, dtype=torch.long, device=noise.device),
        torch.ones(1, dtype=torch.long, device=noise.device),
        model.expert.cond_kv(model.encode_context(ctx)),
        model.tactile_kv(policy._touch([touch])),
    )
    with torch.no_grad():
        return model.advance(state, model.config.total_steps).actions


def _chunk_start_ms(policy: TacForcingPolicy, obs: dict, touch: np.ndarray, repeats: int) -> float:
    """Median cost of a chunk start: the context encoder (the backbone for a VLM), its K/V, block 1."""
    times = []
    for seed in range(repeats):
        t0 = time.perf_counter()
        policy.start(obs, touch, seed=seed)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def _streaming_ms(policy: TacForcingPolicy, obs: dict, touch: np.ndarray, repeats: int) -> float:
    """Median cost of one push: encode touch, S expert steps on the cached context."""
    cfg = policy.config
    times = []
    for chunk in range(max(1, repeats // (cfg.num_blocks - 1))):
        state, _ = policy.start(obs, touch, seed=chunk)
        for _ in range(cfg.num_blocks - 1):
            t0 = time.perf_counter()
            state, _ = policy.step(state, touch)
            times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def _alternating_ms(
    policy: TacForcingPolicy, sessions: int, repeats: int, setups: tuple[Callable[[], object], ...]
) -> list[float]:
    """Median cost of one cross-session push of ``sessions`` sessions after each of ``setups``
    (each sets the policy or torch up), timed in turns on the same states, so machine load hits
    every setup alike; the first turn of each warms up."""
    rng = np.random.default_rng(1)
    inputs = [fake_observation(policy.config, rng) for _ in range(sessions)]
    obs, touch = [o for o, _ in inputs], [t for _, t in inputs]
    states, _ = policy.start_batch(obs, touch, list(range(sessions)))
    times: list[list[float]] = [[] for _ in setups]
    for turn in range(repeats + 1):
        for i, setup in enumerate(setups):
            setup()
            t0 = time.perf_counter()
            policy.step_batch(states, touch)
            if turn:
                times[i].append((time.perf_counter() - t0) * 1e3)
    return [statistics.median(t) for t in times]


def _set_invariant(policy: TacForcingPolicy, on: bool) -> Callable[[], None]:
    return lambda: setattr(policy.model, "batch_invariant", on)


def _batched_step_ms(policy: TacForcingPolicy, sessions: int, repeats: int) -> dict[str, float]:
    """Today's batched step and the batch-invariant one, side by side."""
    setups = (_set_invariant(policy, False), _set_invariant(policy, True))
    try:
        batched, invariant = _alternating_ms(policy, sessions, repeats, setups)
    finally:
        policy.model.batch_invariant = False
    return {"batched_ms": batched, "invariant_ms": invariant, "invariant_over_batched": invariant / batched}


THREAD_BATCHES = (1, 2, 4, 6, 8, 16)  # sessions per push in the one-thread / all-threads comparison


def _threads_step_ms(policy: TacForcingPolicy, sessions: int, repeats: int, threads: int) -> dict[str, float]:
    """The batch-invariant push on one torch thread and on ``threads``, side by side: where the
    server's ``--parallel-from`` lies."""
    before = torch.get_num_threads()
    policy.model.batch_invariant = True
    try:
        one, many = _alternating_ms(
            policy,
            sessions,
            repeats,
            (lambda: torch.set_num_threads(1), lambda: torch.set_num_threads(threads)),
        )
    finally:
        torch.set_num_threads(before)
        policy.model.batch_invariant = False
    return {"one_thread_ms": one, "all_threads_ms": many, "speedup": one / many}


def param_counts(policy: TacForcingPolicy) -> dict[str, int]:
    model = policy.model
    parts = {"context_encoder": model.context_encoder, "expert": model.expert}
    if model.tactile_encoder is not None:
        parts["tactile_encoder"] = model.tactile_encoder
    counts = {name: sum(p.numel() for p in part.parameters()) for name, part in parts.items()}
    counts["total"] = sum(p.numel() for p in model.parameters())
    return counts


def _backbone_kv_bytes(policy: TacForcingPolicy, obs: dict) -> int:
    """Bytes of every backbone layer's keys/values for one observation: what a session would retain
    with π0-style joint attention instead of our projected final hidden states (measured, not sized)."""
    encoder = policy.model.context_encoder
    ctx = policy.context_inputs([obs])
    with torch.no_grad():
        out = encoder.backbone(**encoder.backbone_inputs(ctx.images, ctx.instruction), use_cache=True)
    cache = getattr(out, "cache", None) or out.past_key_values  # transformers 5 renamed it
    layers = cache.layers
    return sum(t.numel() * t.element_size() for layer in layers for t in (layer.keys, layer.values))


def vlm_figures(config: ModelConfig, path: str, device: str, repeats: int) -> dict:
    """The same figures for the hf context encoder on the VLM folder ``path``, keys prefixed ``vlm_``."""
    policy = random_policy(config.replace(context_encoder="hf", context_path=path), device=device)
    obs, touch = fake_observation(policy.config, np.random.default_rng(0))
    policy.start(obs, touch, seed=0)  # warm-up
    encoder = policy.model.context_encoder
    return {
        "vlm_path": path,
        "vlm_chunk_start_ms": _chunk_start_ms(policy, obs, touch, max(5, repeats // 3)),
        "vlm_streaming_ms_per_block": _streaming_ms(policy, obs, touch, repeats),
        "vlm_state_bytes_per_session": policy.start(obs, touch, seed=0)[0].nbytes(),
        "vlm_prefix_tokens": encoder.num_tokens,
        "vlm_backbone_params": encoder.backbone_parameters(),
        "vlm_backbone_kv_bytes": _backbone_kv_bytes(policy, obs),
        "vlm_params": param_counts(policy),
    }


def per_block_figures(
    policy: TacForcingPolicy, obs: dict, touch: np.ndarray, repeats: int
) -> dict[str, float]:
    """What a robot waits for: a chunk start, a streaming block, a re-planned block (ms, medians)."""
    dev = torch.device(policy.device)
    return {
        "chunk_start_ms": _chunk_start_ms(policy, obs, touch, max(5, repeats // 3)),
        "streaming_ms_per_block": _streaming_ms(policy, obs, touch, repeats),
        "replan_ms_per_block": _median_ms(lambda: _replan(policy, obs, touch), max(5, repeats // 3), dev),
    }


def run_model_bench(
    config: ModelConfig, device: str = "cpu", repeats: int = 30, vlm: str | None = None, beside: bool = False
) -> dict:
    """Every figure quiet; with ``beside`` the per-block figures again beside `numpy_neighbour`."""
    started = time.perf_counter()
    policy = random_policy(config, device=device)
    obs, touch = fake_observation(config, np.random.default_rng(0))
    with torch.no_grad():
        for _ in range(3):  # warm-up
            _replan(policy, obs, touch)
    result = {
        "device": device,
        "torch_threads": torch.get_num_threads(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "(unset: OpenMP's default, spinning a while)"),
        "config": config.to_dict(),
        "load_average_1min": os.getloadavg()[0],  # other jobs on the cores slow every figure
        **per_block_figures(policy, obs, touch, repeats),
        "state_bytes_per_session": policy.start(obs, touch, seed=0)[0].nbytes(),
        "params": param_counts(policy),
    }
    result["streaming_over_replan"] = result["streaming_ms_per_block"] / result["replan_ms_per_block"]
    result["batched_step"] = {str(n): _batched_step_ms(policy, n, repeats) for n in BATCHES}
    most = os.cpu_count() or 1
    if torch.device(device).type == "cpu" and most > 1:
        result["threads_step_most"] = most
        result["threads_step"] = {str(n): _threads_step_ms(policy, n, repeats, most) for n in THREAD_BATCHES}
    window_one = random_policy(config.replace(window=1), device=device)
    result["streaming_ms_per_block_window_1"] = _streaming_ms(window_one, obs, touch, repeats)
    if beside:
        result.update(_beside_numpy(policy, obs, touch, repeats, result))
    if vlm is not None:
        result.update(vlm_figures(config, vlm, device, repeats))
    result["bench_s"] = time.perf_counter() - started
    return result


def _beside_numpy(policy: TacForcingPolicy, obs: dict, touch: np.ndarray, repeats: int, quiet: dict) -> dict:
    """The per-block figures beside a numpy process, and each over its quiet figure."""
    from tacforcing.server.benchmarks.contention import NUMPY_NEIGHBOUR, numpy_neighbour

    with numpy_neighbour():
        beside = per_block_figures(policy, obs, touch, repeats)
        load = os.getloadavg()[0]
    return {
        "beside_numpy": {**beside, "neighbour": NUMPY_NEIGHBOUR, "load_average_1min": load},
        "beside_numpy_over_quiet": {k: v / quiet[k] for k, v in beside.items()},
    }


def print_report(r: dict) -> None:
    cfg = r["config"]
    print(
        f"model bench on {r['device']} ({r['torch_threads']} threads), mode={cfg['mode']}, "
        f"K={cfg['num_blocks']} B={cfg['block_size']} S={cfg['steps_per_block']}, params={r['params']['total']:,}"
    )
    print(f"  chunk start (context + K/V + block 1)          : {r['chunk_start_ms']:8.2f} ms")
    print(f"  streaming per block (S steps, cached context) : {r['streaming_ms_per_block']:8.2f} ms")
    print(f"  re-plan per block (context + N steps)          : {r['replan_ms_per_block']:8.2f} ms")
    print(
        f"  ratio streaming / re-plan                      : {r['streaming_over_replan']:8.3f} (goal <= 0.2)"
    )
    print(
        f"  streaming per block, window w=1                : {r['streaming_ms_per_block_window_1']:8.2f} ms"
    )
    print(f"  retained state per session                     : {r['state_bytes_per_session']:,} bytes")
    for n, b in r["batched_step"].items():
        print(
            f"  push of {n:>2} sessions, batched / batch-invariant : {b['batched_ms']:8.2f} / "
            f"{b['invariant_ms']:.2f} ms (x{b['invariant_over_batched']:.3f}, goal <= 1.15)"
        )
    for n, t in r.get("threads_step", {}).items():
        print(
            f"  push of {n:>2} sessions, 1 / {r['threads_step_most']} torch threads       : {t['one_thread_ms']:8.2f} / "
            f"{t['all_threads_ms']:.2f} ms (x{t['speedup']:.2f} faster on {r['threads_step_most']})"
        )
    if "beside_numpy" in r:
        b, ratio = r["beside_numpy"], r["beside_numpy_over_quiet"]
        print(f"  beside {b['neighbour']}:")
        print(
            f"    chunk start / streaming block : {b['chunk_start_ms']:.2f} / {b['streaming_ms_per_block']:.2f} ms "
            f"(x{ratio['chunk_start_ms']:.2f} / x{ratio['streaming_ms_per_block']:.2f} the quiet figures)"
        )
    print(f"  bench took {r['bench_s']:.0f} s")
    if "vlm_path" in r:
        _print_side_by_side(r)


def _print_side_by_side(r: dict) -> None:
    print(
        f"context encoders side by side (VLM: {r['vlm_path']}, {r['vlm_backbone_params']:,} backbone params)"
    )
    print(f"  {'':38s} {'scratch':>14s} {'vlm':>14s}")
    rows = [
        ("chunk start (context + block 1), ms", "chunk_start_ms", "vlm_chunk_start_ms", ".2f"),
        ("streaming per block, ms", "streaming_ms_per_block", "vlm_streaming_ms_per_block", ".2f"),
        ("retained state per session, bytes", "state_bytes_per_session", "vlm_state_bytes_per_session", ",d"),
    ]
    for label, scratch, vlm, fmt in rows:
        print(f"  {label:38s} {r[scratch]:>14{fmt}} {r[vlm]:>14{fmt}}")
    print(f"  prefix tokens (VLM)                    {r['vlm_prefix_tokens']:>29,d}")
    print(
        f"  all backbone layers' K/V, bytes        {r['vlm_backbone_kv_bytes']:>29,d}  (the π0-style alternative)"
    )


def bench_model_command(args: BenchModelOptions) -> int:
    """Run the bench (server/commands.py applied --torch-threads before torch loaded); 0 on success."""
    config = ModelConfig(mode=args.mode)
    with tempfile.TemporaryDirectory() as tmp:
        vlm = args.vlm
        if vlm == "tiny":
            from tacforcing.server.model.hf_tiny import write_tiny_idefics3

            vlm = str(write_tiny_idefics3(Path(tmp) / "tiny-idefics3"))
        result = run_model_bench(config, args.device, args.repeats, vlm, beside=not args.quiet_only)
    print_report(result)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, sort_keys=True))
        print(f"  wrote {args.json}")
    return 0
