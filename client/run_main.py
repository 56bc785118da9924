"""The body of `tacforcing run`: episodes on a robot the caller makes (the simulator's command passes
its :class:`~tacforcing.sim.robot.SimRobot`), a per-episode line, a summary."""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from tacforcing.client.api import Code, PolicyError
from tacforcing.client.connection import connect
from tacforcing.client.loop import SERVER_GONE, ControlLoop, LoopOptions
from tacforcing.client.policy_client import ClientOptions, PolicyClient
from tacforcing.client.redact import protect, quiet_chatty
from tacforcing.client.robots.base import Robot
from tacforcing.client.run_options import RunOptions, VizOptions
from tacforcing.client.stats import EpisodeStats, latency_summary
from tacforcing.client.transports import Security


def summarize(episodes: list[EpisodeStats]) -> dict:
    """Success, stalls, round trips and faults over all episodes (latencies in ms)."""
    ok = [e.success is True for e in episodes]
    faults: dict[str, int] = {}
    rejected: dict[str, int] = {}
    for e in episodes:
        for k, v in e.faults.items():
            faults[k] = faults.get(k, 0) + v
        for k, v in e.rejected.items():
            rejected[k] = rejected.get(k, 0) + v
    return {
        "episodes": len(episodes),
        "successes": int(sum(ok)),
        "success_rate": float(np.mean(ok)) if ok else 0.0,
        "failures": [e.failure for e in episodes],
        "aborted": sum(e.aborted is not None for e in episodes),
        "stall_ms": latency_summary([s for e in episodes for s in e.stall_s]),
        "rtt_ms": latency_summary([s for e in episodes for s in e.rtt_s]),
        "server_ms": latency_summary([s for e in episodes for s in e.server_ms], 1.0),
        "hold_ticks": sum(e.hold_ticks for e in episodes),
        "faults": faults,
        "rejected": rejected,
        "reconnects": sum(e.reconnects for e in episodes),
        "retries": sum(e.retries for e in episodes),
        "per_episode": [e.summary() for e in episodes],
    }


def _client(opts: RunOptions, security: Security) -> PolicyClient:
    options = ClientOptions(
        timeout_s=opts.timeout, budget_s=opts.budget, image_encoding="jpeg" if opts.jpeg else "raw"
    )
    return connect(opts.server, opts.transport, security=security, options=options)


def _viz(opts: VizOptions, stack: ExitStack):  # noqa: ANN202 - a SessionViz or None
    if not opts.wanted:
        return None
    from tacforcing.client.viz import SessionViz

    viz = SessionViz(save=opts.rerun, connect=opts.rerun_connect, serve_port=opts.rerun_serve)
    stack.callback(viz.close)
    return viz


EXIT_ABORTED = 3  # every episode ran, but some were cut short (faults, an outage): see "aborted"
EXIT_REFUSED = 4  # the server refused, or could not be reached: the run stopped


# (task, image size) -> a robot that plays that task's episodes
RobotFactory = Callable[..., Robot]


def run(
    opts: RunOptions,
    make_robot: RobotFactory,
    viz: VizOptions | None = None,
    security: Security | None = None,
) -> int:
    """Run the episodes, print one line each and a summary; 0 when every episode ran to its end,
    3 when every episode ran but some were cut short (``aborted`` says why), 4 when the server refused
    or could not be reached (the run stopped), 130 on Ctrl-C. The ``--json`` summary is written on
    every exit path: the finished episodes plus the interrupted one (``interrupted`` says why)."""
    logging.basicConfig(level=opts.log_level.upper(), format="%(levelname)s %(name)s: %(message)s")
    protect(logging.getLogger().handlers, [(security or Security()).token])  # never in a log line
    quiet_chatty(logging.getLogger().level)
    try:  # LoopOptions holds the rule; checked before connecting, not at the first episode
        LoopOptions(rt_priority=opts.rt_priority)
    except ValueError as exc:
        print(f"tacforcing run: --rt-priority: {exc}", file=sys.stderr)
        return 2
    episodes: list[EpisodeStats] = []
    rc = 0
    try:
        _episodes(opts, make_robot, viz or VizOptions(), security or Security(), episodes)
        cut = sum(e.aborted is not None for e in episodes)
        if cut:
            print(f"tacforcing run: {cut} of {len(episodes)} episodes cut short", file=sys.stderr)
            rc = EXIT_ABORTED
    except PolicyError as exc:  # incompatible model, bad token, server gone for good
        print(f"tacforcing run: {exc}", file=sys.stderr)
        rc = EXIT_REFUSED
    except KeyboardInterrupt:
        print("tacforcing run: interrupted", file=sys.stderr)
        rc = 130
    finally:
        summary = summarize(episodes)
        summary["interrupted"] = sum(e.interrupted is not None for e in episodes)
        if opts.json:
            Path(opts.json).write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "per_episode"}, indent=1))
    return rc


def _episodes(
    opts: RunOptions,
    make_robot: RobotFactory,
    viz_opts: VizOptions,
    security: Security,
    episodes: list[EpisodeStats],
) -> None:
    with ExitStack() as stack:
        client = _client(opts, security)
        stack.callback(client.close)
        # Cameras as the served model wants them, unless told otherwise (then the check may refuse).
        image_size = opts.image_size or client.server_info().image_size
        robot = make_robot(opts.task, image_size=image_size)
        stack.callback(robot.close)
        viz = _viz(viz_opts, stack)
        for i in range(opts.episodes):
            seed = opts.seed + i
            robot.reset(seed=seed)
            loop = ControlLoop(
                robot,
                client,
                LoopOptions(
                    max_steps=opts.max_steps,
                    realtime=opts.realtime,
                    rt_priority=opts.rt_priority,
                    seed=seed,
                ),
                observer=viz.episode(opts.task, seed) if viz else None,
            )
            try:
                stats = loop.run()
            except BaseException as exc:  # the summary still reports this episode, marked
                loop.stats.interrupted = f"{type(exc).__name__}: {exc}"[:200]
                episodes.append(loop.stats)
                raise
            if viz:
                viz.end(stats.success, stats.failure or stats.aborted)
            episodes.append(stats)
            if stats.aborted == SERVER_GONE:  # no point starting the next episode
                stats.interrupted = stats.aborted
                raise PolicyError(Code.UNAVAILABLE, f"episode {i}: {SERVER_GONE}")
            s = stats.summary()
            print(
                f"episode {i} seed {seed}: success={stats.success} failure={stats.failure} "
                f"steps={stats.steps} holds={stats.hold_ticks} stall p50/max {s['stall_ms']['p50']:.1f}/"
                f"{s['stall_ms']['max']:.1f} ms rtt p50 {s['rtt_ms']['p50']:.1f} ms faults={dict(stats.faults)}"
                + (f" aborted: {stats.aborted}" if stats.aborted else ""),
                flush=True,
            )
