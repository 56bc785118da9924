"""`python -m tacforcing.sim.expert_eval`: the per-task record of the reactive expert against the best
touch-free plan, and the information-latency oracle and precision envelope built on it."""

import argparse
import json
import subprocess
import sys

import pytest

from tacforcing.sim.dart import ExecutionNoise
from tacforcing.sim.expert_eval import run_episodes, task_record, touch_period


def test_expert_eval_writes_the_reactive_record(tmp_path):
    out = tmp_path / "experts.json"
    cmd = [sys.executable, "-m", "tacforcing.sim.expert_eval", "--task", "lift_can", "--episodes", "2"]
    cmd += ["--seed0", "123", "--tune-episodes", "0", "--json", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    (record,) = json.loads(out.read_text())
    assert record["task"] == "lift_can" and record["episodes"] == 2 and record["test_seed0"] == 123
    assert record["reactive"] == 1.0 and record["best_touch_free"] is None  # no search asked
    assert record["touch_refresh"] == "block" and record["grip_noise_mm"] == record["arm_noise_mm"] == 0.0
    first = record["first_reaction_step"]
    assert first["episodes_without"] == 0 and 50 <= first["min"] <= first["max"] < 200  # the fill's onset


def test_the_best_touch_free_plan_is_chosen_on_tuning_seeds_and_run_on_the_test_seeds(monkeypatch):
    from tacforcing.sim import expert_eval
    from tacforcing.sim.experts.pinch_lift import LiftCanExpert

    grid = [{**LiftCanExpert.default_plan, "grip": g} for g in (1.0, 2.0, 3.0)]
    monkeypatch.setattr(LiftCanExpert, "touch_free_grid", classmethod(lambda cls: grid))
    calls = []

    def fake_run(task, seeds, reactive=True, plan=None, period=5, noise=None):
        calls.append((seeds, reactive, plan and plan["grip"]))
        wins = (
            {None: 2, 1.0: 0, 2.0: 2, 3.0: 1}[plan and plan["grip"]] if seeds.start < 700_000 or plan else 2
        )
        return {"success": wins, "dropped": len(seeds) - wins}, [None] * len(seeds)

    monkeypatch.setattr(expert_eval, "run_episodes", fake_run)
    record = task_record("lift_can", episodes=2, seed0=123, tune_episodes=2)
    assert record["touch_free_plan"]["grip"] == 2.0 and record["touch_free_tuning"]["success"] == 1.0
    assert calls[-1] == (range(123, 125), False, 2.0)  # the winner, on the test seeds
    assert all(c[0] == range(700_000, 700_002) for c in calls[1:-1])  # the search never sees them
    assert record["best_touch_free"] == 1.0 and record["touch_free_failures"] == {"dropped": 0}


@pytest.mark.parametrize(
    "value, steps", [("step", 1), ("block", 5), ("chunk", 50), ("never", None), ("7", 7)]
)
def test_touch_refresh_names_and_numbers(value, steps):
    assert touch_period(value) == steps


@pytest.mark.parametrize("value", ["0", "-5", "often", "2.5"])
def test_a_wrong_touch_refresh_is_refused_with_the_choices(value):
    with pytest.raises(argparse.ArgumentTypeError, match="step, block, chunk, never"):
        touch_period(value)


def test_a_wrong_noise_level_ends_in_one_line(tmp_path):
    cmd = [sys.executable, "-m", "tacforcing.sim.expert_eval", "--task", "lift_can", "--grip-noise-mm", "-1"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--grip-noise-mm" in out.stderr and "Traceback" not in out.stderr


def test_the_oracle_reacts_only_when_it_reads_touch():
    seeds = range(30, 33)
    counts, first = run_episodes("lift_can", seeds, period=None)
    assert first == [None, None, None] and counts.get("success", 0) == 0  # never reading touch: dropped
    counts, first = run_episodes("lift_can", seeds, period=10)
    assert all(s is not None and s % 10 == 0 for s in first)
    counts, _ = run_episodes("lift_can", seeds, period=5)
    assert counts == {"success": 3}


def test_execution_noise_is_reproducible_and_changes_the_outcome_only_through_the_commands():
    seeds = range(40, 42)
    noisy = ExecutionNoise(grip_mm=2.0, arm_mm=1.0)
    assert run_episodes("lift_bar", seeds, noise=noisy) == run_episodes("lift_bar", seeds, noise=noisy)
    _, clean_first = run_episodes("lift_bar", seeds)
    _, noisy_first = run_episodes("lift_bar", seeds, noise=noisy)
    assert clean_first != noisy_first  # the noise reaches the physics (the expert sees its effect)
