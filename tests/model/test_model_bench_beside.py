"""`bench model` beside a numpy process: the neighbour really computes, and the report holds the
per-block figures beside it with their ratio to the quiet ones."""

from __future__ import annotations

import os
import time

from tacforcing.server.benchmarks.contention import NUMPY_NEIGHBOUR, numpy_neighbour
from tacforcing.server.benchmarks.model_bench import run_model_bench
from tacforcing.server.model import tiny_config


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_the_neighbour_computes_with_its_default_threads_and_stops_after(monkeypatch):
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")  # ours: the neighbour must not inherit it
    with numpy_neighbour() as proc:
        start = _cpu_s(proc.pid)
        with open(f"/proc/{proc.pid}/environ", "rb") as f:
            assert b"OPENBLAS_NUM_THREADS" not in f.read()
        time.sleep(0.5)
        assert _cpu_s(proc.pid) - start > 0.05
    assert proc.poll() is not None


def test_the_report_has_the_figures_beside_the_neighbour():
    result = run_model_bench(tiny_config(), repeats=3, beside=True)
    beside, ratio = result["beside_numpy"], result["beside_numpy_over_quiet"]
    assert beside["neighbour"] == NUMPY_NEIGHBOUR
    for key in ("chunk_start_ms", "streaming_ms_per_block", "replan_ms_per_block"):
        assert beside[key] > 0 and ratio[key] == beside[key] / result[key]
    assert result["bench_s"] > 0
