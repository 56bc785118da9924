"""Closed-loop evaluation: simulator episodes through the same client–server path a robot uses.

``inproc`` calls the server core directly (fast sweeps); ``grpc`` and ``zmq`` start the real
services on 127.0.0.1 in this process and connect the robot client over the network stack. The
same seeds give the same episodes on every transport. Evaluation seeds start at ``EVAL_SEED0``,
far from the demonstration seeds (0 … episodes−1), so no evaluated scene was demonstrated.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from tacforcing.client.api import PolicyTransport
from tacforcing.client.loop import LoopObserver, LoopOptions, run_episode
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.progress import Progress
from tacforcing.client.robots.sim import SimRobot
from tacforcing.client.transports import TRANSPORTS, open_transport
from tacforcing.server.evaluation.inproc import InProcessTransport
from tacforcing.server.evaluation.options import EVAL_SEED0
from tacforcing.server.evaluation.report import EpisodeResult
from tacforcing.server.evaluation.transports import EVAL_TRANSPORTS, INPROC
from tacforcing.server.fields import DEVICE
from tacforcing.server.model import TacForcingPolicy
from tacforcing.server.serving.app import AppOptions, ServingApp, only
from tacforcing.server.serving.core import new_core
from tacforcing.server.serving.grpc_service import GrpcOptions
from tacforcing.server.serving.sessions import SessionStore
from tacforcing.server.serving.zmq_service import ZmqOptions
from tacforcing.sim.commands import ALL_TASKS


def task_list(task: str) -> list[str]:
    """The tasks ``--task`` names: one simulator task, or every one for ``all``."""
    from tacforcing.sim import TASKS
    from tacforcing.sim.registry import check_task

    return list(TASKS) if check_task(task, allow=ALL_TASKS) == ALL_TASKS else [task]


def load_policy(
    checkpoint: str,
    device: str = DEVICE,
    steps_per_block: int | None = None,
    noise_scale: float | None = None,
    continuity_actions: int | None = None,
) -> TacForcingPolicy:
    """The checkpoint's policy, with any sampling setting that is not None instead of the
    checkpoint's: ``steps_per_block`` (the progress p is continuous in training, so any S is a valid
    sampler of the same weights), ``noise_scale`` (the temperature), ``continuity_actions`` (the
    chunk-start pull toward the last commanded action)."""
    settings = {
        "steps_per_block": steps_per_block,
        "noise_scale": noise_scale,
        "continuity_actions": continuity_actions,
    }
    changes = {name: value for name, value in settings.items() if value is not None}
    return TacForcingPolicy.from_pretrained(checkpoint, device, **changes)


@contextlib.contextmanager
def transport_factory(policy: TacForcingPolicy, transport: str) -> Iterator[Callable[[], PolicyTransport]]:
    """A connect function for the robot client, backed by a server that lives for the ``with`` block."""
    if transport == INPROC:
        core = new_core(policy, SessionStore())
        try:
            yield lambda: InProcessTransport(core)
        finally:
            core.batcher.stop()
        return
    if transport not in TRANSPORTS:
        raise ValueError(f"transport must be one of {', '.join(EVAL_TRANSPORTS)}, got {transport!r}")
    loopback = AppOptions(grpc=GrpcOptions(port=0), zmq=ZmqOptions(port=0), drain_s=0.0, grace_s=1.0)
    app = ServingApp(policy, only([transport], loopback))
    try:
        address = app.address(transport)
        yield lambda: open_transport(transport, address)
    finally:
        app.drain()


@dataclass
class EvalPlan:
    tasks: Sequence[str]
    episodes: int
    seed0: int = EVAL_SEED0
    transport: str = INPROC


def evaluate(
    policy: TacForcingPolicy,
    plan: EvalPlan,
    progress: bool = True,
    observer_for: Callable[[str, int], LoopObserver | None] | None = None,
    robot_for: Callable[[str, int], SimRobot] | None = None,
) -> list[EpisodeResult]:
    """Run ``plan.episodes`` seeded episodes of every task; one robot per task, one session per episode.
    ``robot_for(task, image_size)`` makes each task's robot (default: a plain :class:`SimRobot`)."""
    image_size = policy.config.image_size[0]
    make_robot = robot_for or (lambda task, size: SimRobot(task, image_size=size))
    results: list[EpisodeResult] = []
    bar = Progress(len(plan.tasks) * plan.episodes, enabled=progress, unit="ep")
    with transport_factory(policy, plan.transport) as connect:
        for task in plan.tasks:
            robot = make_robot(task, image_size)
            for i in range(plan.episodes):
                seed = plan.seed0 + i
                robot.reset(seed=seed)
                client = PolicyClient(connect, ClientOptions(timeout_s=30.0, budget_s=60.0))
                observer = observer_for(task, seed) if observer_for else None
                stats = run_episode(robot, client, LoopOptions(seed=seed), observer=observer)
                client.close()
                end = getattr(observer, "end", None)  # a recorder that marks how episodes ended
                if end is not None:
                    end(stats.success, stats.failure or stats.aborted)
                results.append(
                    EpisodeResult(
                        task=task,
                        seed=seed,
                        success=bool(stats.success),
                        failure=stats.failure or ("aborted" if stats.aborted else None),
                        steps=stats.steps,
                        mean_stall_ms=1e3 * sum(stats.stall_s) / max(1, len(stats.stall_s)),
                        rtt_ms=[1e3 * x for x in stats.rtt_s],
                        holds=stats.hold_ticks,
                    )
                )
                wins = sum(r.success for r in results)
                bar.update(
                    1,
                    f"{task} seed {seed}: {'success' if stats.success else stats.failure} | {wins}/{len(results)}",
                )
    bar.close()
    return results
