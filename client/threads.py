"""Thread policy of the processes that compute: serving, evaluation, collection, benchmarks, training.

Two thread pools share our cores: torch's OpenMP pool and numpy's OpenBLAS pool, and both spin
between operations by default. Beside a second process of either kind they take turns at spinning
instead of computing (a numpy 400 x 400 matrix loop slowed `bench model` 95x). So every command that
computes chooses its torch intra-op threads, lets idle OpenMP threads sleep (OMP_WAIT_POLICY=PASSIVE)
and caps numpy's BLAS threads — before torch starts its pool. Standard library only: the robot
client's dependencies stay as they are; threadpoolctl (the server and sim extras) caps a BLAS pool
that is already loaded, the environment variables cap the ones that load later.
"""

from __future__ import annotations

import os
import sys
from dataclasses import asdict, dataclass

_OMP_ENV = ("OMP_NUM_THREADS",)
_BLAS_ENV = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


@dataclass(frozen=True)
class ThreadPolicy:
    torch_threads: int  # torch intra-op threads
    blas_threads: int  # numpy's BLAS threads
    omp_wait_policy: str  # what OpenMP reads when torch loads
    blas_capped_by: str  # "threadpoolctl", "environment" or "not capped" (numpy's BLAS was loaded already)

    def record(self) -> dict[str, object]:
        return asdict(self)


def apply_thread_policy(torch_threads: int, blas_threads: int = 1) -> ThreadPolicy:
    """Set this process's policy; call it before torch is imported (it also works after, but then
    OpenMP's wait policy is the one torch loaded with). An OMP_WAIT_POLICY already set is kept."""
    if torch_threads < 1 or blas_threads < 1:
        raise ValueError(f"thread counts must be >= 1, got {torch_threads} and {blas_threads}")
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    for name in _OMP_ENV:
        os.environ[name] = str(torch_threads)  # torch's default intra-op count when it loads
    for name in _BLAS_ENV:
        os.environ[name] = str(blas_threads)
    capped = _cap_blas(blas_threads)
    if "torch" in sys.modules:  # after the cap: torch sets its own BLAS's threads with its count
        sys.modules["torch"].set_num_threads(torch_threads)
    return ThreadPolicy(torch_threads, blas_threads, os.environ["OMP_WAIT_POLICY"], capped)


_LIMITERS: list[object] = []  # threadpoolctl limiters live as long as the process


def _cap_blas(threads: int) -> str:
    if "numpy" not in sys.modules:
        return "environment"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return "not capped"
    _LIMITERS.append(threadpool_limits(limits=threads, user_api="blas"))
    return "threadpoolctl"
