"""A neighbour process for the benchmarks' "beside" figures: what shares our cores on a real box.

`numpy_neighbour` is an ordinary numpy process (its BLAS pool at the library's default, as an
analysis script runs) doing 400 x 400 matrix products with 1 ms pauses: beside it, a torch process
with default thread pools ran 95x slower per block, because both pools spin between operations.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator

NUMPY_NEIGHBOUR = "numpy 400 x 400 matrix products with 1 ms pauses, default BLAS threads, in a loop"
_LOOP = """
import time
import numpy as np
a = np.random.default_rng(0).random((400, 400))
print("ready", flush=True)
while True:
    a @ a
    time.sleep(0.001)
"""


def _ordinary_env() -> dict[str, str]:
    """This environment without our thread policy: the neighbour is not one of our processes."""
    ours = (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "BLIS_NUM_THREADS",
        "OMP_WAIT_POLICY",
    )
    return {k: v for k, v in os.environ.items() if k not in ours}


@contextlib.contextmanager
def numpy_neighbour() -> Iterator[subprocess.Popen]:
    """Run `NUMPY_NEIGHBOUR` for the block (it has started its loop when the block starts)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _LOOP], stdout=subprocess.PIPE, text=True, env=_ordinary_env()
    )
    try:
        if proc.stdout is None or proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the numpy neighbour did not start (exit status {proc.poll()})")
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=30)
