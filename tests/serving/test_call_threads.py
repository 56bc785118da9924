"""Model calls of a few sessions run on one torch thread, larger ones on all the server was given."""

from __future__ import annotations

import threading

import pytest
import torch

from tacforcing.client.protocol.messages import PushTactile, StartChunk
from tacforcing.server.serving.batcher import MicroBatcher
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.jobs import StepJob
from tacforcing.server.serving.sessions import SessionStore
from tacforcing.server.serving.threads import CallThreads
from tests.serving.helpers import episode_inputs


@pytest.fixture
def restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_calls_below_the_threshold_get_one_thread_and_the_rest_all():
    threads = CallThreads(parallel_from=6, most=4)
    assert [threads.threads_for(n) for n in (1, 5, 6, 32)] == [1, 1, 4, 4]
    assert CallThreads(parallel_from=0, most=4).threads_for(1) == 4  # 0: every call on all
    assert CallThreads(parallel_from=6, most=1).threads_for(32) == 1
    with pytest.raises(ValueError, match="parallel_from"):
        CallThreads(parallel_from=-1)


def test_a_call_runs_at_its_count_and_the_caller_gets_its_own_back(restore_threads):
    threads = CallThreads(parallel_from=3, most=2)
    torch.set_num_threads(2)
    with threads.running(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2  # e.g. `tacforcing eval`'s own thread, serving in process
    torch.set_num_threads(1)
    with threads.running(3):
        assert torch.get_num_threads() == 2
    assert torch.get_num_threads() == 1


class _CountingPolicy:
    """Records the torch threads each model call ran with."""

    def __init__(self, policy) -> None:
        self._policy, self.seen = policy, []

    def __getattr__(self, name: str):
        return getattr(self._policy, name)

    def step_batch(self, states, tactiles):
        self.seen.append((len(states), torch.get_num_threads()))
        return self._policy.step_batch(states, tactiles)


def test_the_batcher_sets_each_calls_threads_by_its_size(policy, restore_threads):
    counting = _CountingPolicy(policy)
    obs, frames = episode_inputs(policy.config, seed=1)
    states = [policy.start(obs, frames[0], seed)[0] for seed in range(3)]
    batcher = MicroBatcher(counting, max_batch=8, max_wait_s=0.0, threads=CallThreads(3, most=2))
    torch.set_num_threads(2)
    batcher.run_all([StepJob(states[0], frames[1], None)])
    batcher.run_all([StepJob(s, frames[1], None) for s in states])  # one caller, one call of 3
    assert counting.seen == [(1, 1), (3, 2)]
    assert torch.get_num_threads() == 2  # the calling thread's own count, after the lone call too


def test_a_server_core_runs_a_lone_push_on_one_thread(policy, restore_threads):
    torch.set_num_threads(2)
    counting = _CountingPolicy(policy)
    core = new_core(counting, SessionStore(max_sessions=2), parallel_from=6)
    obs, frames = episode_inputs(policy.config, seed=2)
    start = core.handle(StartChunk("", 1, obs["images"], obs["proprio"], obs["instruction"], frames[0], 0))
    seen: list = []
    worker = threading.Thread(
        target=lambda: seen.append(core.handle(PushTactile(start.session_id, 2, 1, frames[1])))
    )
    worker.start()
    worker.join(timeout=60)
    core.batcher.stop()
    assert seen and seen[0].block_index == 2
    assert counting.seen == [(1, 1)]


def test_the_server_says_how_it_threads_its_model_calls(policy, restore_threads, caplog):
    from tacforcing.server.serving.app import AppOptions, ServingApp

    torch.set_num_threads(2)
    with caplog.at_level("INFO", logger="tacforcing.serve"):
        app = ServingApp(policy, AppOptions(grpc=None, zmq=None, parallel_from=8))
    app.drain()
    assert "model calls of 8+ sessions on 2 torch threads, smaller ones on 1" in caplog.text
