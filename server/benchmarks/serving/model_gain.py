"""The served model's own batching gain, timed inside a server process between the bench's phases:
what the capacity ratio of batching on / off is to be read against.

A batched push of n sessions costs ``step_ms[n]``; its gain is ``n · step_ms[1] / step_ms[n]``, the
factor by which batching makes one session's push cheaper. The capacity of a batching server at a
latency budget cannot exceed the gain at the batches that budget allows: on a CPU whose matrices are
already compute-bound at one session the gain stays small whatever the serving layer does.
"""

from __future__ import annotations

import contextlib
import statistics
import time

import numpy as np

from tacforcing.server.model import TacForcingPolicy, fake_observation
from tacforcing.server.serving.threads import CallThreads

SIZES = (1, 2, 4, 8, 16)


def step_ms_by_sessions(
    policy: TacForcingPolicy,
    sizes: tuple[int, ...] = SIZES,
    repeats: int = 10,
    threads: CallThreads | None = None,
) -> dict[int, float]:
    """Median milliseconds of one ``step_batch`` over n sessions, for each n in ``sizes``; the sizes
    take turns in every repeat (a drift of the machine's speed falls on all of them alike), each
    on the torch threads the server's batcher would give it (``threads``; None: as they are). The
    first turn warms up and is not counted."""
    rng = np.random.default_rng(1)
    inputs = [fake_observation(policy.config, rng) for _ in range(max(sizes))]
    obs, touch = [o for o, _ in inputs], [t for _, t in inputs]
    states, _ = policy.start_batch(obs, touch, list(range(len(inputs))))
    times: dict[int, list[float]] = {n: [] for n in sizes}
    for turn in range(repeats + 1):
        for n in sizes:
            with threads.running(n) if threads is not None else contextlib.nullcontext():
                t0 = time.perf_counter()
                policy.step_batch(states[:n], touch[:n])
                elapsed = (time.perf_counter() - t0) * 1e3
            if turn:
                times[n].append(elapsed)
    return {n: statistics.median(t) for n, t in times.items()}


def batching_gain(step_ms: dict[int, float]) -> dict[int, float]:
    """``n · step_ms[1] / step_ms[n]`` for each n: how much cheaper a session's push is in a batch of n."""
    one = step_ms[1]
    return {n: n * one / ms for n, ms in step_ms.items()}
