"""Soak (-m slow, about 11 minutes): 64 sessions at 6 Hz for 10 minutes against a server process —
no errors, no block later than its period, flat RSS. Prints one line a minute (figures for the
README are those lines)."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.server.benchmarks.serving.procs import start_server
from tacforcing.server.benchmarks.serving.sustained import run_level
from tacforcing.server.model import fake_observation, tiny_config

SESSIONS, MINUTES = 64, 10


@pytest.mark.slow
@pytest.mark.hang_s(20 * 60)  # ten one-minute levels plus their warm-ups run past the default 600 s
def test_64_sessions_at_6_hz_for_10_minutes():
    server = start_server("tiny", batching=True)
    try:
        obs, tactile = fake_observation(tiny_config(), np.random.default_rng(0))
        rss = []
        for minute in range(MINUTES):
            level = run_level(server.hello["zmq"], SESSIONS, 60.0, obs, tactile)
            rss.append(server.ask("rss"))
            print(f"minute {minute + 1}: {level} rss {rss[-1] / 2**20:.1f} MiB", flush=True)
            assert level["errors"] == 0 and level["late_blocks"] == 0
            assert level["blocks"] >= 0.99 * level["expected_blocks"]
        assert rss[-1] <= 1.1 * rss[0]  # flat after the first minute's warm-up
    finally:
        server.close()
