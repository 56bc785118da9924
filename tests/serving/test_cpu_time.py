"""CPU time of a process from /proc: what `bench serve` reports per reply at each capacity level."""

from __future__ import annotations

import os
import sys
import time

import pytest

from tacforcing.server.benchmarks.serving.cpu_time import CpuMeter, cpu_from_stat, process_cpu_s

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def test_a_command_name_with_spaces_and_parentheses_does_not_shift_the_fields():
    ticks = os.sysconf("SC_CLK_TCK")
    text = f"4242 (a) b (c) S 1 2 3 4 5 6 7 8 9 10 {3 * ticks} {ticks} 0 0 20 0 1 0"
    assert cpu_from_stat(text) == pytest.approx(4.0)


def test_the_meter_counts_cpu_spent_and_not_time_slept():
    meter = CpuMeter(os.getpid())
    time.sleep(0.3)
    own_idle, server_idle = meter.read()
    end = time.process_time() + 0.3
    while time.process_time() < end:
        pass
    own, server = meter.read()
    assert own_idle < 0.15 and own >= 0.3
    assert server is not None and server >= 0.25  # /proc counts in clock ticks


def test_no_such_process_reads_as_unknown():
    assert process_cpu_s(2**22 + 12345) is None  # above the kernel's pid_max
    assert CpuMeter(None).read()[1] is None
