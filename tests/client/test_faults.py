"""Safety under faults: a dead server, a late reply, a lost reply, NaN and out-of-limit blocks."""

from __future__ import annotations

import numpy as np
import pytest

from tacforcing.client import ClientOptions, LoopOptions, PolicyClient, run_episode
from tacforcing.client.grpc_transport import GrpcTransport
from tacforcing.client.zmq_transport import ZmqTransport
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.zmq_service import ZmqOptions
from tests.client.conftest import B, address
from tests.client.helpers import MeddlingTransport, RecordingRobot, lost_reply, with_actions

FAST = ClientOptions(timeout_s=0.3, budget_s=0.6, retries=2, backoff_s=0.01)


def transport_for(app, transport: str):
    cls = GrpcTransport if transport == "grpc" else ZmqTransport
    return lambda: cls(address(app, transport))


def assert_held_in_place(robot: RecordingRobot, tick: int) -> None:
    """Tick ``tick`` (0-based) is a hold at exactly the target of the tick before it."""
    kind, target = robot.ticks[tick]
    assert kind == "hold"
    np.testing.assert_array_equal(target, robot.ticks[tick - 1][1])


@pytest.mark.parametrize("transport", ["grpc", "zmq"])
def test_server_killed_mid_chunk_robot_holds_then_recovers(make_app, sim_robot, transport):
    apps = [make_app()]
    ports = (apps[0].listeners["grpc"].port, apps[0].listeners["zmq"].port)

    killed: list[int] = []  # the hold count when the server went

    def kill(tick: int) -> None:
        if robot.kinds().count("a") == B + 2:  # during block 2 of the first chunk
            apps[0].drain()
            killed.append(robot.holds)

    def revive(holds: int) -> None:
        # the server comes back on the same port while the robot holds (holds before the kill, a
        # block late on a loaded machine, do not count)
        if killed and len(apps) == 1 and holds - killed[0] == 2:
            apps.append(
                make_app(grpc=GrpcOptions(port=ports[0], reflection=False), zmq=ZmqOptions(port=ports[1]))
            )

    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot, on_apply=kill, on_hold=revive)
    client = PolicyClient(transport_for(apps[0], transport), FAST)
    stats = run_episode(robot, client, LoopOptions(max_steps=6 * B, seed=0, reconnect_backoff_s=0.05))
    kinds = robot.kinds()
    second_end = [i for i, k in enumerate(kinds) if k == "a"][2 * B - 1]  # block 2's last action
    assert kinds[second_end + 1] == "H"  # the push after block 2 failed: hold at once
    assert_held_in_place(robot, second_end + 1)
    assert stats.faults and set(stats.faults) <= {"UNAVAILABLE", "DEADLINE_EXCEEDED"}
    assert 1 <= stats.reconnects <= stats.reconnect_attempts and stats.aborted is None
    assert stats.steps == 6 * B and robot.kinds().endswith("a" * B)  # playing again after recovery
    assert (
        stats.chunks_started >= 2 and len(apps) == 2 and len(apps[1].store) == 0
    )  # fresh chunk, new session


def test_realtime_commands_never_stop_through_an_outage(make_app, sim_robot):
    # Defect 5 of the audit: after the server died the first hold came 2 ticks late, and while the
    # client reconnected no command went out for 0.34-1.0 s. Measured on the client's own clock.
    apps = [make_app()]
    port = apps[0].listeners["zmq"].port
    killed: list[int] = []

    def kill(tick: int) -> None:
        if not killed and robot.kinds().count("a") == B + 2:
            apps[0].drain()
            killed.append(robot.holds)

    def revive(holds: int) -> None:  # back on the same port after ~0.5 s of holding
        if killed and len(apps) == 1 and holds - killed[0] == 15:
            apps.append(make_app(grpc=None, zmq=ZmqOptions(port=port)))

    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot, on_apply=kill, on_hold=revive)
    client = PolicyClient(transport_for(apps[0], "zmq"), FAST)
    options = LoopOptions(max_steps=8 * B, seed=0, realtime=True, reconnect_backoff_s=0.05)
    stats = run_episode(robot, client, options)
    period = 1.0 / sim_robot.spec.control_hz
    gaps = np.diff(robot.times)
    assert stats.faults and stats.aborted is None and len(apps) == 2 and robot.kinds().endswith("a")
    # every tick is commanded; the bound is for a loaded machine's jitter, not for a silent stretch
    assert gaps.max() < 5 * period, f"{gaps.max() * 1e3:.0f} ms without a command"


@pytest.mark.parametrize(
    "reason, corrupt",
    [
        ("non_finite", lambda a: a.__setitem__((2, 3), np.nan)),
        ("out_of_limits", lambda a: a.__setitem__((0, 6), 1.0)),  # thumb closure limit is 0.07 m
        ("step_too_large", lambda a: a.__setitem__((4, 0), a[3, 0] + 0.2)),
    ],
)
def test_bad_block_rejected_robot_held(app, sim_robot, reason, corrupt):
    meddle = lambda n, block: with_actions(block, corrupt) if n == 2 else block  # noqa: E731
    client = PolicyClient(lambda: MeddlingTransport(GrpcTransport(address(app, "grpc")), meddle), FAST)
    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot)
    stats = run_episode(robot, client, LoopOptions(max_steps=3 * B, seed=0))
    assert dict(stats.rejected) == {reason: 1} and not stats.faults
    assert robot.kinds() == "a" * B + "H" + "a" * (2 * B - 1)  # none of the bad block played
    assert_held_in_place(robot, B)
    assert stats.chunks_started == 2 and stats.aborted is None


def test_lost_reply_retried_with_same_sequence(app, sim_robot):
    meddle = lambda n, block: lost_reply(block) if n == 2 else block  # noqa: E731
    client = PolicyClient(lambda: MeddlingTransport(ZmqTransport(address(app, "zmq")), meddle), FAST)
    sim_robot.reset(seed=0)
    stats = run_episode(sim_robot, client, LoopOptions(max_steps=3 * B, seed=0))
    assert stats.retries == 1 and stats.replayed_blocks == 1  # the server answered from its cache
    assert not stats.faults and stats.hold_ticks == 0 and stats.blocks_received == 3
    assert client.sequence == 3  # the retry reused sequence 2


def test_late_reply_holds_tick_by_tick_in_realtime(app, sim_robot):
    import time

    def slow(n, block):
        if n == 2:
            time.sleep(0.15)  # about 4.5 ticks at 30 Hz
        return block

    client = PolicyClient(lambda: MeddlingTransport(GrpcTransport(address(app, "grpc")), slow), FAST)
    sim_robot.reset(seed=0)
    robot = RecordingRobot(sim_robot)
    stats = run_episode(robot, client, LoopOptions(max_steps=2 * B + 6, seed=0, realtime=True))
    kinds = robot.kinds()
    lead = len(kinds) - len(kinds.lstrip("H"))  # a first block late on a loaded machine is held too
    after = kinds[lead + B :]
    late = len(after) - len(after.lstrip("H"))
    assert not stats.faults and kinds[lead:].startswith("a" * B + "H")
    assert late >= 3 and after[late:].startswith("a")  # held on every tick of the 0.15 s, then played
    for tick in range(lead + B, lead + B + late):
        assert_held_in_place(robot, tick)
    # the push leaves a tick before its block is due, so the stall is the delay less up to a tick
    assert max(stats.stall_s) >= 0.15 - 1.5 / sim_robot.spec.control_hz
