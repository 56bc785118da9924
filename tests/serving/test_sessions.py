"""Session store rules through the transport-free core: TTL, age cap, size cap, end, sequence reuse."""

from __future__ import annotations

import pytest

from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import EndSession, PushTactile, StartChunk
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.sessions import SessionStore
from tests.serving.helpers import episode_inputs


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock():
    return FakeClock()


@pytest.fixture
def core(policy, clock):
    core = new_core(policy, SessionStore(max_sessions=2, ttl_s=10.0, max_age_s=100.0, clock=clock))
    yield core
    core.batcher.stop()


def _start(core, policy, session_id: str = "", sequence: int = 1):
    obs, frames = episode_inputs(policy.config, 0)
    return core.handle(
        StartChunk(session_id, sequence, obs["images"], obs["proprio"], obs["instruction"], frames[0], seed=0)
    ), frames


def _code(fn) -> Code:
    with pytest.raises(PolicyError) as err:
        fn()
    return err.value.code


def test_idle_ttl_evicts(core, policy, clock):
    reply, frames = _start(core, policy)
    clock.now += 9.0
    core.handle(PushTactile(reply.session_id, 2, 1, frames[1]))  # activity refreshes the idle timer
    clock.now += 9.0
    assert core.handle(PushTactile(reply.session_id, 3, 1, frames[2])).block_index == 3
    clock.now += 10.5
    with pytest.raises(PolicyError) as err:
        core.handle(PushTactile(reply.session_id, 4, 1, frames[3]))
    assert err.value.code is Code.NOT_FOUND and "expired" in err.value.message
    assert len(core.store) == 0


def test_sweep_frees_idle_sessions(core, policy, clock):
    _start(core, policy)
    clock.now += 11
    assert core.store.sweep() == 1 and len(core.store) == 0


def test_age_cap_evicts_active_sessions(core, policy, clock):
    reply, frames = _start(core, policy)
    seq = 1
    while clock.now + 9.0 - 1000.0 <= 100.0:  # busy every 9 s (under the TTL) up to the 100 s cap
        clock.now += 9.0
        seq += 1
        reply, _ = _start(core, policy, reply.session_id, seq)
    clock.now += 9.0
    with pytest.raises(PolicyError) as err:
        core.handle(PushTactile(reply.session_id, seq + 1, reply.chunk_id, frames[1]))
    assert err.value.code is Code.NOT_FOUND and "age cap" in err.value.message


def test_max_sessions_refuses_rather_than_evicting(core, policy, clock):
    first, frames = _start(core, policy)
    _start(core, policy)
    assert _code(lambda: _start(core, policy)) is Code.RESOURCE_EXHAUSTED
    assert core.handle(PushTactile(first.session_id, 2, 1, frames[1])).block_index == 2  # untouched
    core.handle(EndSession(first.session_id))
    _start(core, policy)  # room again


def test_end_session_frees_everything(core, policy):
    reply, _ = _start(core, policy)
    freed = core.handle(EndSession(reply.session_id)).freed_bytes
    assert freed > 0 and core.store.total_bytes() == 0 and len(core.store) == 0
    assert _code(lambda: core.handle(EndSession(reply.session_id))) is Code.NOT_FOUND


def test_sequence_reuse_across_kinds_is_refused(core, policy):
    reply, frames = _start(core, policy)
    assert (
        _code(lambda: core.handle(PushTactile(reply.session_id, 1, 1, frames[1]))) is Code.FAILED_PRECONDITION
    )
    again, _ = _start(core, policy, reply.session_id, 1)  # a retried start: same reply, same chunk
    assert again.replayed and again.chunk_id == 1 and len(core.store) == 1


def test_draining_refuses_new_sessions_but_serves_live_ones(core, policy):
    reply, frames = _start(core, policy)
    core.begin_drain()
    assert _code(lambda: _start(core, policy)) is Code.UNAVAILABLE
    assert core.handle(PushTactile(reply.session_id, 2, 1, frames[1])).block_index == 2
