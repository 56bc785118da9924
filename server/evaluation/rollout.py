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
from typing import Any

from tacforcing.client.api import PolicyTransport
from tacforcing.client.loop import LoopObserver, LoopOptions, run_episode
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.progress import Progress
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
from tacforcing.sim.robot import SimRobot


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


@dataclass(frozen=True)
class PolicySpec:
    """What `load_policy` needs: how a worker process loads the same policy."""

    checkpoint: str
    device: str = DEVICE
    steps_per_block: int | None = None
    noise_scale: float | None = None
    continuity_actions: int | None = None

    def load(self) -> TacForcingPolicy:
        return load_policy(
            self.checkpoint, self.device, self.steps_per_block, self.noise_scale, self.continuity_actions
        )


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
                observer = observer_for(task, seed) if observer_for else None
                results.append(run_one(robot, connect, task, seed, observer))
                _progress(bar, results)
    bar.close()
    return results


def evaluate_in_workers(
    spec: PolicySpec, plan: EvalPlan, workers: int, progress: bool = True, torch_threads: int = 1
) -> list[EpisodeResult]:
    """`evaluate` with the episodes shared among ``workers`` spawned processes, each with its own
    policy (loaded from ``spec``, on ``torch_threads``), server and robots: the same results, in the
    same order, as one process on as many threads."""
    from tacforcing.sim.workers import ordered_map

    jobs = [(task, plan.seed0 + i) for task in plan.tasks for i in range(plan.episodes)]
    results: list[EpisodeResult] = []
    bar = Progress(len(jobs), enabled=progress, unit="ep")
    for result in ordered_map(
        _worker_episode, jobs, workers, _worker_setup, (spec, plan.transport, torch_threads)
    ):
        results.append(result)
        _progress(bar, results)
    bar.close()
    return results


def run_one(
    robot: SimRobot,
    connect: Callable[[], PolicyTransport],
    task: str,
    seed: int,
    observer: LoopObserver | None,
) -> EpisodeResult:
    """One seeded episode through a fresh client session."""
    robot.reset(seed=seed)
    client = PolicyClient(connect, ClientOptions(timeout_s=30.0, budget_s=60.0))
    stats = run_episode(robot, client, LoopOptions(seed=seed), observer=observer)
    client.close()
    end = getattr(observer, "end", None)  # a recorder that marks how episodes ended
    if end is not None:
        end(stats.success, stats.failure or stats.aborted)
    return EpisodeResult(
        task=task,
        seed=seed,
        success=bool(stats.success),
        failure=stats.failure or ("aborted" if stats.aborted else None),
        steps=stats.steps,
        mean_stall_ms=1e3 * sum(stats.stall_s) / max(1, len(stats.stall_s)),
        rtt_ms=[1e3 * x for x in stats.rtt_s],
        holds=stats.hold_ticks,
    )


def _progress(bar: Progress, results: list[EpisodeResult]) -> None:
    last, wins = results[-1], sum(r.success for r in results)
    outcome = "success" if last.success else last.failure
    bar.update(1, f"{last.task} seed {last.seed}: {outcome} | {wins}/{len(results)}")


_WORKER: dict[str, Any] = {}  # a worker process's policy, server connection and robots


def _worker_setup(spec: PolicySpec, transport: str, torch_threads: int) -> None:
    """Load the policy and start its server for the worker's lifetime (the pool ends the process)."""
    import torch

    torch.set_num_threads(torch_threads)
    policy = spec.load()
    stack = contextlib.ExitStack()
    _WORKER.update(
        connect=stack.enter_context(transport_factory(policy, transport)),
        image_size=policy.config.image_size[0],
        robots={},
        stack=stack,
    )


def _worker_episode(job: tuple[str, int]) -> EpisodeResult:
    task, seed = job
    robots = _WORKER["robots"]
    if task not in robots:
        robots[task] = SimRobot(task, image_size=_WORKER["image_size"])
    return run_one(robots[task], _WORKER["connect"], task, seed, None)
