"""A realtime section: no automatic garbage collection, a short GIL switch interval and (where
allowed) SCHED_FIFO while it runs; everything as before afterwards, also after an exception."""

import gc
import os
import sys

import pytest

from tacforcing.client.loop import LoopOptions
from tacforcing.client.realtime import SWITCH_INTERVAL_S, collect_young, fifo_allowed, realtime_section
from tacforcing.client.run_main import run
from tacforcing.client.run_options import RunOptions


def test_the_section_sets_and_restores_the_process_settings():
    interval, policy = sys.getswitchinterval(), os.sched_getscheduler(0)
    assert gc.isenabled()
    with pytest.raises(RuntimeError), realtime_section():
        assert not gc.isenabled()
        assert sys.getswitchinterval() == pytest.approx(min(interval, SWITCH_INTERVAL_S))
        assert os.sched_getscheduler(0) == policy  # priority 0: the scheduler is left alone
        collect_young()  # runs although automatic collection is off
        raise RuntimeError("the episode failed")
    assert gc.isenabled() and sys.getswitchinterval() == pytest.approx(interval)


def test_overlapping_sections_restore_the_settings_only_when_the_last_ends():
    # Several loops in one process (a fleet benchmark, two arms): the first section to end must not
    # turn the collector back on under the others, nor leave the short interval behind.
    interval = sys.getswitchinterval()
    first, second = realtime_section(), realtime_section()
    first.__enter__()
    second.__enter__()
    first.__exit__(None, None, None)  # ends before the second: the second still runs realtime
    assert not gc.isenabled()
    assert sys.getswitchinterval() == pytest.approx(min(interval, SWITCH_INTERVAL_S))
    second.__exit__(None, None, None)
    assert gc.isenabled() and sys.getswitchinterval() == pytest.approx(interval)


@pytest.mark.skipif(not fifo_allowed(), reason="this machine refuses SCHED_FIFO")
def test_a_priority_runs_the_thread_under_fifo_and_gives_it_back():
    policy = os.sched_getscheduler(0)
    with realtime_section(priority=5):
        assert os.sched_getscheduler(0) == os.SCHED_FIFO
        assert os.sched_getparam(0).sched_priority == 5
    assert os.sched_getscheduler(0) == policy


def test_a_priority_out_of_range_is_refused():
    with pytest.raises(ValueError, match="0..99"), realtime_section(priority=100):
        pass
    with pytest.raises(ValueError, match="rt_priority"):
        LoopOptions(rt_priority=-1)
    no_robot = lambda *a, **k: pytest.fail("refused before any robot is made")  # noqa: E731
    assert run(RunOptions(task="lift_can", server="127.0.0.1:1", rt_priority=120), no_robot) == 2
