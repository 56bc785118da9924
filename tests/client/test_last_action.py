"""The loop tells a server whose model reads it the target the robot commands now: nothing at the
episode's first chunk, then the last action played — or the target held after a refused block."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client.grpc_transport import GrpcTransport
from tacforcing.client.loop import LoopOptions, run_episode
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.server.model import random_policy
from tacforcing.server.model.policy import TacForcingPolicy
from tacforcing.server.serving.app import ServingApp
from tests.client.conftest import B, app_options, safe_norm, sim_config
from tests.client.helpers import MeddlingTransport, RecordingRobot, with_actions


class SeenStarts(MeddlingTransport):
    """Records each StartChunk request on its way out."""

    def __init__(self, inner, meddle, starts: list) -> None:
        super().__init__(inner, meddle)
        self.starts = starts

    def start_chunk(self, request, timeout_s):
        self.starts.append(request)
        return super().start_chunk(request, timeout_s)


@pytest.fixture
def serve():
    apps: list[ServingApp] = []

    def make(reads: bool) -> ServingApp:
        cfg = sim_config().replace(last_action_input=reads)
        policy = TacForcingPolicy(random_policy(cfg, seed=0).model, safe_norm(cfg), "cpu", model_id="la-test")
        apps.append(ServingApp(policy, app_options()))
        return apps[-1]

    yield make
    for app in apps:
        app.drain()


def too_large(actions: np.ndarray) -> None:
    actions[4, 0] = actions[3, 0] + 0.2


def test_the_held_target_not_the_refused_block_goes_out(serve, sim_robot):
    app, starts = serve(True), []
    meddle = lambda n, block: with_actions(block, too_large) if n == 2 else block  # noqa: E731
    connect = lambda: SeenStarts(GrpcTransport(app.address("grpc")), meddle, starts)  # noqa: E731
    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot)
    stats = run_episode(
        robot, PolicyClient(connect, ClientOptions(timeout_s=5.0)), LoopOptions(max_steps=3 * B, seed=0)
    )
    assert stats.chunks_started == 2 and dict(stats.rejected) == {"step_too_large": 1}
    assert starts[0].last_action is None  # the episode's first chunk: nothing commanded yet
    held = robot.ticks[B - 1][1]  # block 1's last action, still commanded when block 2 was refused
    np.testing.assert_array_equal(starts[1].last_action, held)
    assert starts[1].last_action.dtype == np.float32


def test_nothing_goes_to_a_model_that_does_not_read_it(serve, sim_robot):
    app, starts = serve(False), []
    meddle = lambda n, block: with_actions(block, too_large) if n == 2 else block  # noqa: E731
    connect = lambda: SeenStarts(GrpcTransport(app.address("grpc")), meddle, starts)  # noqa: E731
    sim_robot.reset(seed=0)
    run_episode(
        sim_robot, PolicyClient(connect, ClientOptions(timeout_s=5.0)), LoopOptions(max_steps=3 * B, seed=0)
    )
    assert len(starts) == 2 and all(s.last_action is None for s in starts)
