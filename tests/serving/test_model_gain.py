"""The served model's own batching gain, as `bench serve` reports it beside the capacity ratio."""

from __future__ import annotations

import pytest

from tacforcing.server.benchmarks.serving.model_gain import batching_gain, step_ms_by_sessions
from tacforcing.server.model import random_policy, tiny_config


def test_gain_is_how_much_cheaper_a_session_s_push_is_in_a_batch():
    gain = batching_gain({1: 20.0, 2: 25.0, 4: 32.0, 8: 80.0})
    assert gain == pytest.approx({1: 1.0, 2: 1.6, 4: 2.5, 8: 2.0})


def test_every_size_is_timed_on_the_real_model():
    step_ms = step_ms_by_sessions(random_policy(tiny_config()), sizes=(1, 2, 4), repeats=2)
    assert list(step_ms) == [1, 2, 4] and all(ms > 0 for ms in step_ms.values())
