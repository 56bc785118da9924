"""The capacity search of `bench serve`: repeats are whole passes over the levels, the servers
taking turns at every level of a pass; a level's p99 is the median over passes (a pass that left
before it counts as over budget), and a capacity under a budget is the longest passing prefix."""

from __future__ import annotations

import numpy as np

from tacforcing.server.benchmarks.serving import capacity, sustained

# p99 of every run by server and level: "slow" goes over 100 ms at 6 sessions, "fast" never
P99 = {
    "fast": {1: 20, 2: 20, 4: 30, 6: 35, 8: 40, 10: 45, 12: 60, 14: 70, 16: 90},
    "slow": {1: 20, 2: 40, 4: 70, 6: 500},
}
calls: list[tuple[str, int]] = []


def _run(address: str, sessions: int, p99: float, seconds: float = 1.0) -> dict:
    calls.append((address, sessions))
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
        "seconds": seconds,
    }


def _with_outliers(address, sessions, seconds, obs, tactile, *_):  # noqa: ANN001, ANN202
    # every third run 30 ms slower: each level of these passes gets exactly one such run
    return _run(address, sessions, P99[address][sessions] + (30 if (len(calls) + 1) % 3 == 0 else 0))


def _search(monkeypatch, level, addresses=("fast", "slow"), **kw):  # noqa: ANN001, ANN202
    calls.clear()
    monkeypatch.setattr(sustained, "run_level", level)
    names = {a: a for a in addresses}
    return capacity.capacity_side_by_side(
        names, {}, np.zeros(1), kw.pop("budgets", (50.0, 100.0)), 1.0, 16, lambda _m: None, **kw
    )


def test_passes_take_turns_and_capacities_follow_the_median(monkeypatch):
    found = _search(monkeypatch, _with_outliers, repeats=3)
    one_pass = [
        ("fast", 1),
        ("slow", 1),
        ("fast", 2),
        ("slow", 2),
        ("fast", 4),
        ("slow", 4),
        ("fast", 6),
        ("slow", 6),
    ]
    one_pass += [("fast", n) for n in (8, 10, 12, 14, 16)]
    assert calls == one_pass * 3  # turns within a pass; "slow" leaves each pass after 6 (500 ms)
    assert [level["sessions"] for level in found["fast"]["levels"]] == [1, 2, 4, 6, 8, 10, 12, 14, 16]
    assert [level["repeats"] for level in found["slow"]["levels"]] == [3, 3, 3, 3]
    assert found["slow"]["levels"][-1]["p99_ms"] == 500
    # medians ignore the outlier runs; capacity = the last level of the passing prefix
    assert [level["p99_ms"] for level in found["fast"]["levels"]] == [20, 20, 30, 35, 40, 45, 60, 70, 90]
    assert found["fast"]["max_sessions_by_budget"] == {"50": 10, "100": 16}
    assert found["slow"]["max_sessions_by_budget"] == {"50": 2, "100": 4}


def test_a_pass_cut_short_counts_as_over_budget_where_it_did_not_reach(monkeypatch):
    def level(address, sessions, seconds, obs, tactile, *_):  # noqa: ANN001, ANN202
        first_pass = len(calls) < 2
        return _run(address, sessions, 500 if first_pass and sessions == 2 else P99[address][sessions])

    found = _search(monkeypatch, level, addresses=("slow",), repeats=3)
    levels = {lv["sessions"]: lv for lv in found["slow"]["levels"]}
    assert levels[2]["p99_ms_runs"] == [500, 40, 40] and levels[2]["p99_ms"] == 40
    assert levels[4]["repeats"] == 2 and levels[4]["p99_ms"] == 70  # median of 70, 70 and "over"
    assert found["slow"]["max_sessions_by_budget"] == {"50": 2, "100": 4}

    found = _search(monkeypatch, level, addresses=("slow",), repeats=1)
    assert found["slow"]["max_sessions_by_budget"] == {"50": 1, "100": 1}  # one pass: the transient stands


def test_a_level_most_passes_missed_has_no_median_within_any_budget(monkeypatch):
    def level(address, sessions, seconds, obs, tactile, *_):  # noqa: ANN001, ANN202
        return _run(address, sessions, 20 if len(calls) >= 4 or sessions == 1 else 900)

    found = _search(monkeypatch, level, addresses=("slow",), repeats=3)
    # passes 1 and 2 stopped at 2 sessions; only pass 3 ran 4: its median is "over", not 20
    levels = {lv["sessions"]: lv for lv in found["slow"]["levels"]}
    assert levels[4]["repeats"] == 1 and levels[4]["p99_ms"] is None
    assert found["slow"]["max_sessions_by_budget"] == {"50": 1, "100": 1}


def test_small_levels_run_long_enough_for_their_samples(monkeypatch):
    seen: list[tuple[int, float]] = []

    def level(address, sessions, seconds, obs, tactile, *_):  # noqa: ANN001, ANN202
        seen.append((sessions, seconds))
        return _run(address, sessions, P99[address][sessions], seconds)

    calls.clear()
    monkeypatch.setattr(sustained, "run_level", level)
    found = capacity.capacity_side_by_side(
        {"slow": "slow"}, {}, np.zeros(1), (100.0,), 5.0, 16, lambda _m: None, repeats=1, samples=120
    )
    # 120 replies at 6 Hz: 20 s for one session, 10 s for two, 5 s (the floor) from four on
    assert seen == [(1, 20.0), (2, 10.0), (4, 5.0), (6, 5.0)]
    assert [level["seconds"] for level in found["slow"]["levels"]] == [20.0, 10.0, 5.0, 5.0]
    assert capacity.level_seconds(3, 5.0, 0) == 5.0  # no sample floor: the level's own time


def test_each_server_s_runs_are_given_its_pid_and_counts_and_report_cpu_and_batch(monkeypatch):
    seen: list[tuple[str, int | None, object]] = []

    def level(address, sessions, seconds, obs, tactile, server_pid, batch_counts):  # noqa: ANN001, ANN202
        seen.append((address, server_pid, batch_counts()))
        cpu = {"fast": 2.0, "slow": 8.0}[address] + (50.0 if len(calls) % 3 == 2 else 0.0)
        run = _run(address, sessions, P99[address][sessions])
        return {**run, "server_cpu_ms_per_reply": cpu, "mean_batch": float(sessions)}

    counts = {"fast": lambda: "fast's", "slow": lambda: "slow's"}
    found = _search(monkeypatch, level, repeats=3, pids={"fast": 11, "slow": 22}, batch_counts=counts)
    assert set(seen) == {("fast", 11, "fast's"), ("slow", 22, "slow's")}
    assert {lv["server_cpu_ms_per_reply"] for lv in found["fast"]["levels"]} == {2.0}  # median of 3 passes
    assert [lv["mean_batch"] for lv in found["slow"]["levels"]] == [1.0, 2.0, 4.0, 6.0]
    assert found["slow"]["levels"][0]["client_cpu_ms_per_reply"] is None  # not measured: absent


def test_mean_batch_is_requests_per_model_call_over_the_level():
    assert sustained._mean_batch((10, 25), (14, 37)) == 3.0  # 12 requests in 4 calls
    assert sustained._mean_batch((10, 25), (10, 25)) is None  # no call in the level
    assert sustained._mean_batch(None, None) is None  # not counted
