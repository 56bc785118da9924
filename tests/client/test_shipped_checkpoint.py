"""What a newcomer meets first: a lift_can episode against the shipped checkpoint, served on port 0."""

from __future__ import annotations

import logging

import pytest

from tacforcing.client import LoopOptions, connect, run_episode
from tacforcing.server.serving.app import ServingApp
from tacforcing.sim.robot import SimRobot
from tests.client.conftest import app_options


@pytest.fixture(scope="module")
def shipped_app():
    from tacforcing.server.assets import demo_checkpoint
    from tacforcing.server.model import TacForcingPolicy

    app = ServingApp(TacForcingPolicy.from_pretrained(demo_checkpoint(), "cpu"), app_options())
    yield app
    app.drain()


def test_a_lift_can_episode_against_the_shipped_checkpoint_warns_of_nothing(shipped_app, caplog):
    client = connect(shipped_app.address("grpc"), "grpc")
    info = client.server_info()
    robot = SimRobot("lift_can", image_size=info.image_size)
    robot.reset(seed=0)
    cut = len(robot.observe().instruction.encode()) > info.max_instruction_bytes
    with caplog.at_level(logging.INFO):
        stats = run_episode(robot, client, LoopOptions(seed=0, max_steps=60))  # some chunk starts
    robot.close()
    client.close()
    assert stats.steps == 60 and stats.aborted is None and stats.chunks_started >= 2
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING], caplog.text
    if cut:  # the task's instruction is longer than the shipped model reads: said once, at INFO
        assert caplog.text.count(f"the model reads the first {info.max_instruction_bytes}") == 1
