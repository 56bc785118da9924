import faulthandler
import os
import sys
import threading

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

# A test that hangs (a blocked ZeroMQ term(), a thread never joined) must not eat CI's whole budget in
# silence: after this many seconds every thread's stack goes to stderr and the run exits, failing.
HANG_S = float(os.environ.get("TACFORCING_TEST_HANG_S", "600"))


def _hang_limit(item) -> float:
    """HANG_S, or longer where a test says it runs longer (``@pytest.mark.hang_s(seconds)``: the soak)."""
    marker = item.get_closest_marker("hang_s")
    return max(HANG_S, float(marker.args[0])) if marker else HANG_S


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    watchdog = threading.Timer(_hang_limit(item), _report_hang_and_exit, args=(item,))
    watchdog.daemon = True
    watchdog.start()
    try:
        yield
    finally:
        watchdog.cancel()


def _report_hang_and_exit(item) -> None:
    capture = item.config.pluginmanager.getplugin("capturemanager")
    if capture is not None:  # write to the real terminal, not to the captured output we are about to lose
        capture.suspend_global_capture(in_=True)
    limit = _hang_limit(item)
    sys.stderr.write(f"\n{item.nodeid} ran over {limit:g} s (TACFORCING_TEST_HANG_S, hang_s); all threads:\n")
    faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
    sys.stderr.flush()
    os._exit(3)


@pytest.fixture(scope="session")
def tiny_vlm(tmp_path_factory):
    """A tiny random SmolVLM/Idefics3 saved like real weights (model + processor + tokenizer)."""
    from tests.vlm import write_tiny_vlm

    return write_tiny_vlm(tmp_path_factory.mktemp("vlm") / "tiny-idefics3")


@pytest.fixture(autouse=True)
def _root_logging_restored():
    """A command run in-process (serve, run) configures the root logger on the stderr pytest
    captured for that test; restored after it, so a later test's lines do not go to a closed stream."""
    import logging

    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    yield
    root.handlers[:] = handlers
    root.setLevel(level)
