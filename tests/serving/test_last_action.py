"""The last commanded action: a model that reads it (``last_action_input``, or chunk-start
continuity) starts each chunk from the target the robot commands now — the one the client sends, or
else the last action the session was sent."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client.protocol.errors import PolicyError
from tacforcing.client.protocol.messages import StartChunk
from tacforcing.client.transports import TRANSPORTS
from tacforcing.server.model import random_policy, tiny_config
from tacforcing.server.serving.app import AppOptions, ServingApp
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.zmq_service import ZmqOptions
from tests.serving.conftest import connect
from tests.serving.helpers import TIMEOUT_S, episode_inputs, stream_chunk

READERS = {"input": {"last_action_input": True}, "continuity": {"continuity_actions": 2}}


@pytest.fixture(scope="module", params=sorted(READERS))
def reading_policy(request):
    return random_policy(tiny_config(**READERS[request.param]), seed=3)


@pytest.fixture
def reading_app(reading_policy):
    loopback = AppOptions(grpc=GrpcOptions(port=0), zmq=ZmqOptions(port=0), drain_s=0.0, grace_s=1.0)
    app = ServingApp(reading_policy, loopback)
    yield app
    app.drain()


def start(wire, obs, tactile, sequence, session_id="", seed=7, last_action=None):
    request = StartChunk(
        session_id,
        sequence,
        obs["images"],
        obs["proprio"],
        obs["instruction"],
        tactile,
        seed,
        last_action=last_action,
    )
    return wire.transport.start_chunk(request, TIMEOUT_S)


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_server_info_says_whether_the_model_reads_it(app, reading_app, transport):
    assert connect(reading_app, transport).info().reads_last_action is True
    assert connect(app, transport).info().reads_last_action is False


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_session_starts_its_next_chunk_from_the_last_action_it_sent(reading_app, reading_policy, transport):
    wire = connect(reading_app, transport)
    obs, frames = episode_inputs(reading_policy.config, seed=1)
    sent = stream_chunk(wire, obs, frames, seed=5)
    last = np.array(sent[-1].actions[-1])
    s = sent[-1].sequence
    second = start(wire, obs, frames[0], s + 1, session_id=sent[-1].session_id)
    said = start(wire, obs, frames[0], 1, last_action=last)  # a fresh session, told the same target
    unsaid = start(wire, obs, frames[0], 1)  # a fresh session: an episode's first chunk
    np.testing.assert_array_equal(second.actions, said.actions)
    assert not np.allclose(second.actions, unsaid.actions)
    if reading_policy.config.continuity_actions:  # the chunk's first action is the target itself
        np.testing.assert_allclose(said.actions[0], last, atol=1e-5)
    # what the client says wins over what the session remembers
    other = start(wire, obs, frames[0], s + 2, session_id=sent[-1].session_id, last_action=last + 0.05)
    told = start(wire, obs, frames[0], 1, last_action=last + 0.05)
    np.testing.assert_array_equal(other.actions, told.actions)


@pytest.mark.parametrize("transport", TRANSPORTS)
@pytest.mark.parametrize(
    "bad, message",
    [(np.zeros(2, np.float32), "shape"), (np.full(3, np.nan, np.float32), "NaN"), (np.zeros(3), "dtype")],
)
def test_a_bad_last_action_is_refused_and_the_session_goes_on(
    reading_app, reading_policy, transport, bad, message
):
    wire = connect(reading_app, transport)
    obs, frames = episode_inputs(reading_policy.config, seed=2)
    first = start(wire, obs, frames[0], 1)
    with pytest.raises(PolicyError) as err:
        start(wire, obs, frames[0], 2, session_id=first.session_id, last_action=bad)
    assert (
        err.value.code == "INVALID_ARGUMENT"
        and "last_action" in err.value.message
        and message in err.value.message
    )
    assert start(wire, obs, frames[0], 2, session_id=first.session_id).chunk_id == 2


def test_a_model_that_does_not_read_it_ignores_it(app, policy):
    wire = connect(app, "grpc")
    obs, frames = episode_inputs(policy.config, seed=3)
    plain = start(wire, obs, frames[0], 1)
    told = start(wire, obs, frames[0], 1, last_action=np.ones(policy.config.action_dim, np.float32))
    np.testing.assert_array_equal(plain.actions, told.actions)


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_bad_last_action_is_refused_whatever_the_model(app, policy, transport):
    wire = connect(app, transport)
    obs, frames = episode_inputs(policy.config, seed=4)
    with pytest.raises(PolicyError) as err:
        start(wire, obs, frames[0], 1, last_action=np.zeros(policy.config.action_dim + 1, np.float32))
    assert err.value.code == "INVALID_ARGUMENT" and "last_action" in err.value.message
