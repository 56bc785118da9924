"""The capacity search of `bench serve`: servers take turns at every level, a level's p99 is the
median of its runs, and a capacity under a budget is the longest passing prefix of levels."""

from __future__ import annotations

import numpy as np

from tacforcing.server.benchmarks.serving import sustained

# p99 of every run by server and level: "slow" passes 100 ms at 6 sessions, "fast" never
P99 = {
    "fast": {1: 20, 2: 20, 4: 30, 6: 35, 8: 40, 10: 45, 12: 60, 14: 70, 16: 90},
    "slow": {1: 20, 2: 40, 4: 70, 6: 500},
}


def _fake_level(address, sessions, seconds, obs, tactile):  # noqa: ANN001, ANN202
    calls.append((address, sessions))
    p99 = P99[address][sessions] + (30 if len(calls) % 3 == 0 else 0)  # an outlier run now and then
    return {
        "sessions": sessions,
        "blocks": 10,
        "errors": 0,
        "p50_ms": 10.0,
        "p99_ms": float(p99),
        "push_p99_ms": float(p99),
        "start_p50_ms": 10.0,
        "start_p99_ms": float(p99),
        "expected_blocks": 10,
    }


calls: list[tuple[str, int]] = []


def test_servers_take_turns_and_capacities_follow_the_median(monkeypatch):
    calls.clear()
    monkeypatch.setattr(sustained, "run_level", _fake_level)
    found = sustained.capacity_side_by_side(
        {"fast": "fast", "slow": "slow"}, {}, np.zeros(1), (50.0, 100.0), 1.0, 16, lambda _m: None, repeats=3
    )
    # both servers at each level, by turns, until "slow" went over the largest budget at 6
    assert calls[:6] == [("fast", 1), ("slow", 1)] * 3
    assert [n for a, n in calls if a == "slow"] == [1] * 3 + [2] * 3 + [4] * 3 + [6] * 3
    assert [level["sessions"] for level in found["fast"]["levels"]] == [1, 2, 4, 6, 8, 10, 12, 14, 16]
    assert found["slow"]["levels"][-1]["p99_ms"] > 100
    # medians ignore the outlier runs; capacity = the last level of the passing prefix
    assert found["fast"]["max_sessions_by_budget"] == {"50": 10, "100": 16}
    assert found["slow"]["max_sessions_by_budget"] == {"50": 2, "100": 4}


def test_small_levels_run_long_enough_for_their_samples(monkeypatch):
    seen: list[tuple[int, float]] = []

    def level(address, sessions, seconds, obs, tactile):  # noqa: ANN001, ANN202
        seen.append((sessions, seconds))
        return {**_fake_level(address, sessions, seconds, obs, tactile), "seconds": seconds}

    calls.clear()
    monkeypatch.setattr(sustained, "run_level", level)
    found = sustained.capacity_side_by_side(
        {"slow": "slow"}, {}, np.zeros(1), (100.0,), 5.0, 16, lambda _m: None, repeats=1, samples=120
    )
    # 120 replies at 6 Hz: 20 s for one session, 10 s for two, 5 s (the floor) from four on
    assert seen == [(1, 20.0), (2, 10.0), (4, 5.0), (6, 5.0)]
    assert [level["seconds"] for level in found["slow"]["levels"]] == [20.0, 10.0, 5.0, 5.0]
    assert sustained.level_seconds(3, 5.0, 0) == 5.0  # no sample floor: the level's own time
