"""Episodes in worker processes, results in job order: `collect --workers N`, `eval --workers N`.

An episode depends on its seed only, so N processes that each build their own scenes (and policy)
give the one-process results, in the same order. Workers are spawned, not forked: MuJoCo's GL
context and torch's thread pools do not survive a fork. Each worker computes on one thread (BLAS,
OpenMP and torch pools of one, idle threads sleeping): two workers on two cores then share nothing
but the memory bus, and a worker's numbers do not depend on how many workers there are.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import field
from typing import Any, TypeVar

J = TypeVar("J")
R = TypeVar("R")

ONE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OMP_WAIT_POLICY": "PASSIVE",
}


def workers_field(help: str) -> Any:
    """``--workers``: processes that share the episodes (1: this process, as before)."""
    return field(default=1, metadata={"min": 1, "help": help})


def check_workers(workers: int) -> int:
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return workers


def ordered_map(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    workers: int,
    setup: Callable[..., None],
    setup_args: tuple[Any, ...] = (),
) -> Iterator[R]:
    """``fn(job)`` for every job, in job order, in ``workers`` spawned processes that each ran
    ``setup(*setup_args)`` first (module-level functions: they are pickled by name). The workers
    inherit `ONE_THREAD` in their environment; results come back as each one's turn is done."""
    check_workers(workers)
    if not jobs:
        return
    context = multiprocessing.get_context("spawn")
    saved = {k: os.environ.get(k) for k in ONE_THREAD}
    os.environ.update(ONE_THREAD)  # read by the children as they start (spawn copies the environment)
    try:
        pool = context.Pool(min(workers, len(jobs)), initializer=setup, initargs=setup_args)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    with pool:
        yield from pool.imap(fn, jobs, chunksize=1)
