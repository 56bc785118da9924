"""An opening StartChunk named by request_id is idempotent: a retry after a lost reply gets the same
session and block, over both transports, and no second session lingers."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client.policy_client import PolicyClient
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import StartChunk
from tacforcing.client.robots.base import Observation
from tacforcing.client.transports import TRANSPORTS, open_transport
from tests.serving.helpers import TIMEOUT_S, episode_inputs


def _start(obs, frames, sequence: int, request_id: str) -> StartChunk:
    return StartChunk("", sequence, obs["images"], obs["proprio"], "", frames[0], 11, request_id)


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_a_retried_opening_returns_the_same_session_and_block(app, policy, transport):
    wire = open_transport(transport, app.address(transport))
    obs, frames = episode_inputs(policy.config, 0)
    first = wire.start_chunk(_start(obs, frames, 1, "open-1"), TIMEOUT_S)  # its reply "lost"
    again = wire.start_chunk(_start(obs, frames, 1, "open-1"), TIMEOUT_S)
    assert again.session_id == first.session_id and again.replayed
    np.testing.assert_array_equal(again.actions, first.actions)
    assert len(app.store) == 1
    later = wire.start_chunk(_start(obs, frames, 2, "open-1"), TIMEOUT_S)  # a later start: same session
    assert (later.session_id, later.chunk_id) == (first.session_id, 2)
    other = wire.start_chunk(_start(obs, frames, 1, "open-2"), TIMEOUT_S)
    assert other.session_id != first.session_id and len(app.store) == 2


class LosesFirstReply:
    """A transport whose first start_chunk reaches the server but whose reply never comes back."""

    def __init__(self, inner) -> None:
        self.inner, self.lost = inner, False

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def start_chunk(self, request, timeout_s):
        block = self.inner.start_chunk(request, timeout_s)
        if not self.lost:
            self.lost = True
            raise PolicyError(Code.DEADLINE_EXCEEDED, "reply lost (test)")
        return block


@pytest.mark.parametrize("transport", list(TRANSPORTS))
def test_the_client_reuses_its_opening_after_a_lost_reply(app, policy, transport):
    client = PolicyClient(lambda: LosesFirstReply(open_transport(transport, app.address(transport))))
    obs, frames = episode_inputs(policy.config, 0)
    robot_obs = Observation(obs["images"], obs["proprio"], obs["instruction"])
    with pytest.raises(PolicyError):
        client.start_chunk(robot_obs, frames[0], seed=1)
    block = client.start_chunk(robot_obs, frames[0], seed=1)  # what the control loop does next
    assert len(app.store) == 1 and block.session_id in {s for s in app.store._sessions}
    assert block.chunk_id == 2  # the retry started a fresh chunk on the session already opened
