"""`bench sim`: both conditions are measured, and the second job really runs beside the second pass."""

from __future__ import annotations

import contextlib
import os

from tacforcing.sim import bench, make_env


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (from /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_the_second_job_runs_while_the_block_runs_and_stops_after():
    with bench.second_job("lift_can", 32) as proc:
        start = _cpu_s(proc.pid)
        bench._replay(make_env("lift_can", render=False), bench._expert_actions("lift_can")[:60])
        assert proc.poll() is None
        assert _cpu_s(proc.pid) - start > 0.05  # it computed while we did
    assert proc.poll() is not None


def test_the_report_holds_both_conditions(monkeypatch):
    entered = []

    @contextlib.contextmanager
    def job(task: str, image_size: int):
        entered.append((task, image_size))
        yield None

    monkeypatch.setattr(bench, "_demos_per_minute", lambda task, size: 1.0)  # timed apart from this test
    result = bench.run_bench("lift_can", image_size=32, repeats=1, job=job)
    assert entered == [("lift_can", 32)] and result["second_job"] == bench.SECOND_JOB
    for condition in ("quiet", "beside_second_job"):
        figures = result[condition]
        # one replay per timing on a shared machine: sizes, not orderings within a few percent
        assert figures["control_step_ms_with_tactile"] > 0 and figures["control_step_ms_physics_only"] > 0
        assert figures["control_step_cpu_ms_with_tactile"] > 0
        assert figures["real_time_factor_render_per_chunk"] > figures["real_time_factor"] > 0
        assert len(figures["load_average_1min"]) == 2
