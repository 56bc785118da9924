"""The body of `tacforcing run`: episodes on the simulator, a per-episode line, a summary."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from contextlib import ExitStack

import numpy as np

from tacforcing.client.api import PolicyError
from tacforcing.client.connection import connect
from tacforcing.client.loop import LoopOptions, run_episode
from tacforcing.client.policy_client import ClientOptions, PolicyClient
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


def _client(args: argparse.Namespace) -> PolicyClient:
    options = ClientOptions(
        timeout_s=args.timeout, budget_s=args.budget, image_encoding="jpeg" if args.jpeg else "raw"
    )
    security = Security(
        args.token or os.environ.get("TACFORCING_TOKEN"),
        args.tls_ca,
        args.tls_cert,
        args.tls_key,
        args.curve_server_cert,
        args.curve_client_cert,
    )
    return connect(args.server, args.transport, security=security, options=options)


def _viz(args: argparse.Namespace, stack: ExitStack):  # noqa: ANN202 - a SessionViz or None
    if not (args.rerun or args.rerun_connect or args.rerun_serve is not None):
        return None
    from tacforcing.client.viz import SessionViz

    viz = SessionViz(save=args.rerun, connect=args.rerun_connect, serve_port=args.rerun_serve)
    stack.callback(viz.close)
    return viz


def run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=args.log_level.upper(), format="%(levelname)s %(name)s: %(message)s")
    episodes: list[EpisodeStats] = []
    try:
        _episodes(args, episodes)
    except PolicyError as exc:  # incompatible model, bad token, server down at the start: nothing moved
        print(f"tacforcing run: {exc}", file=sys.stderr)
        return 4
    summary = summarize(episodes)
    text = json.dumps({k: v for k, v in summary.items() if k != "per_episode"}, indent=1)
    print(text)
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


def _episodes(args: argparse.Namespace, episodes: list[EpisodeStats]) -> None:
    from tacforcing.client.robots.sim import SimRobot

    with ExitStack() as stack:
        client = _client(args)
        stack.callback(client.close)
        # Cameras as the served model wants them, unless told otherwise (then the check may refuse).
        image_size = args.image_size or next(iter(client.server_info().cameras.values()))[0]
        robot = SimRobot(args.task, image_size=image_size)
        stack.callback(robot.close)
        viz = _viz(args, stack)
        for i in range(args.episodes):
            robot.reset(seed=args.seed + i)
            opts = LoopOptions(max_steps=args.max_steps, realtime=args.realtime, seed=args.seed + i)
            stats = run_episode(robot, client, opts, observer=viz)
            episodes.append(stats)
            s = stats.summary()
            print(
                f"episode {i} seed {args.seed + i}: success={stats.success} failure={stats.failure} "
                f"steps={stats.steps} holds={stats.hold_ticks} stall p50/max {s['stall_ms']['p50']:.1f}/"
                f"{s['stall_ms']['max']:.1f} ms rtt p50 {s['rtt_ms']['p50']:.1f} ms faults={dict(stats.faults)}",
                flush=True,
            )
