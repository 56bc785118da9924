"""End to end: simulator episodes through an in-process server over both transports."""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest

from tacforcing.client import ClientOptions, LoopOptions, PolicyError, connect, run_episode
from tacforcing.client.robots.base import RobotSpec
from tests.client.conftest import B, K, address
from tests.client.helpers import RecordingRobot


@pytest.mark.parametrize("transport", ["grpc", "zmq"])
def test_episode_over_transport(app, sim_robot, transport):
    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot)
    client = connect(address(app, transport), transport)
    stats = run_episode(robot, client, LoopOptions(max_steps=2 * K * B + 3, seed=1))
    assert stats.steps == 2 * K * B + 3 and robot.kinds() == "a" * stats.steps
    assert stats.chunks_started == 3 and stats.blocks_received == 2 * K + 1
    assert not stats.faults and not stats.rejected and stats.aborted is None
    assert len(stats.stall_s) == stats.blocks_received and min(stats.rtt_s) > 0
    assert client.sequence == stats.blocks_received and client.session_id == ""  # ended
    assert len(app.store) == 0
    lo, hi = sim_robot.spec.action_low, sim_robot.spec.action_high
    played = np.stack([a for _, a in robot.ticks])
    assert ((played >= lo) & (played <= hi)).all()


def test_same_seed_same_actions(app, sim_robot):
    runs = []
    for transport in ("grpc", "zmq"):
        sim_robot.reset(seed=3)
        robot = RecordingRobot(sim_robot)
        run_episode(robot, connect(address(app, transport), transport), LoopOptions(max_steps=B, seed=7))
        runs.append(np.stack([a for _, a in robot.ticks]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_realtime_paces_at_control_rate(app, sim_robot):
    sim_robot.reset(seed=0)
    steps = 12
    robot = RecordingRobot(sim_robot)
    t0 = time.monotonic()
    stats = run_episode(
        robot, connect(address(app, "grpc"), "grpc"), LoopOptions(max_steps=steps, realtime=True)
    )
    wall = time.monotonic() - t0
    assert stats.steps == steps and not stats.faults
    assert wall >= (steps - 1) / sim_robot.spec.control_hz  # never faster than 30 Hz
    # Every tick is a command; holds only while a block is awaited (before a block, never inside
    # one): how many depends on the machine's load, not asserted.
    kinds = robot.kinds()
    actions_before_each_hold = [kinds[:i].count("a") for i, kind in enumerate(kinds) if kind == "H"]
    assert all(n % B == 0 for n in actions_before_each_hold), kinds  # a block is never cut by a hold


def test_incompatible_server_refused_before_moving(app, sim_robot):
    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot)
    spec = sim_robot.spec
    robot.spec = RobotSpec(
        {"top": (32, 32, 3)},
        spec.proprio_shape,
        spec.tactile_shape,
        7,
        50.0,
        spec.action_low,
        spec.action_high,
        spec.max_step,
    )
    with pytest.raises(PolicyError) as err:
        run_episode(robot, connect(address(app, "zmq"), "zmq", options=ClientOptions(timeout_s=1.0)))
    assert err.value.code == "INCOMPATIBLE"
    assert (
        "cameras" in err.value.message
        and "action_dim" in err.value.message
        and "control_hz" in err.value.message
    )
    assert robot.ticks == []


@pytest.mark.parametrize("transport", ["grpc", "zmq"])
def test_jpeg_images(app, sim_robot, transport):
    pytest.importorskip("cv2")
    sim_robot.reset(seed=0)
    client = connect(address(app, transport), transport, options=ClientOptions(image_encoding="jpeg"))
    stats = run_episode(sim_robot, client, LoopOptions(max_steps=B + 1, seed=0))
    assert stats.blocks_received == 2 and not stats.faults


def test_realtime_reports_where_the_longest_gap_was(app, sim_robot):
    """A tick held up on the loop's own thread (a 60 ms stop and 8 MB touched for the first time
    after the 4th command) is the episode's longest gap: it ends at step 4, with its page faults."""

    def stall(n: int) -> None:
        if n == 4:
            time.sleep(0.06)
            np.ones(1 << 20)  # 8 MB, fresh pages: page faults on the loop's thread

    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot, on_apply=stall)
    stats = run_episode(
        robot, connect(address(app, "zmq"), "zmq"), LoopOptions(max_steps=B + 2, realtime=True)
    )
    summary = stats.summary()
    assert summary["max_command_gap_ms"] > 60 and summary["max_command_gap_step"] == 4
    assert summary["max_command_gap_page_faults"] > 100  # fresh memory: hundreds (the allocator, huge pages)
    assert summary["max_command_gap_preemptions"] >= 0


@pytest.mark.parametrize("realtime", [False, True])
def test_a_late_command_is_a_warning_only_in_realtime(app, sim_robot, realtime, caplog):
    """At simulation speed the world waits for the policy: a slow step there is no fault to warn of."""

    def stall(n: int) -> None:
        if n == 3:
            time.sleep(0.12)  # more than two 33 ms ticks

    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot, on_apply=stall)
    with caplog.at_level(logging.WARNING, logger="tacforcing.client.loop"):
        run_episode(robot, connect(address(app, "zmq"), "zmq"), LoopOptions(max_steps=6, realtime=realtime))
    assert ("since the last command" in caplog.text) == realtime, caplog.text
