"""One closed-loop episode's grip beside the expert's: the right hand's closure commands and the
largest per-finger force on the object, step by step (lift_can, lift_bar).

    python -m experiments.grip_trace CHECKPOINT --task lift_can --seed 500001 [--steps 40:56] [--continuity-actions C]

The policy runs through the in-process server and the robot client, as ``tacforcing eval`` does; the
reactive expert then runs the same seed on its own simulator. Where the two part (a chunk start
that closes the fingers by centimetres, a grip drifting above the expert's) is where a crushed can
was crushed.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

RH_THUMB, RH_INDEX = 14, 15  # the right hand's closure dims in the action layout
OBJECT = {"lift_can": "can", "lift_bar": "bar"}


def _force(env, task: str) -> float:
    from tacforcing.sim.tasks.base import pinch_force

    physics = env.unwrapped.physics
    return float(pinch_force(physics, "rh", physics.geom_ids(OBJECT[task])))


def policy_trace(
    checkpoint: str, task: str, seed: int, continuity_actions: int | None = None
) -> tuple[list[tuple[float, float, float]], object]:
    """(thumb, index closure m, force N) per step of the policy's episode, and its stats."""
    from tacforcing.client.loop import LoopOptions, run_episode
    from tacforcing.client.policy_client import ClientOptions, PolicyClient
    from tacforcing.server.evaluation.rollout import load_policy, transport_factory
    from tacforcing.sim.robot import SimRobot

    policy = load_policy(checkpoint, continuity_actions=continuity_actions)
    rows: list[tuple[float, float, float]] = []

    class Recorder:
        def on_start(self, info, spec) -> None: ...
        def on_block(self, step, block, stall_s) -> None: ...
        def on_event(self, step, kind, detail) -> None: ...
        def on_tick(self, step, robot, action, held) -> None:
            rows.append((float(action[RH_THUMB]), float(action[RH_INDEX]), _force(robot.env, task)))

    with transport_factory(policy, "inproc") as connect:
        robot = SimRobot(task, image_size=policy.config.image_size[0])
        robot.reset(seed=seed)
        client = PolicyClient(connect, ClientOptions(timeout_s=30.0, budget_s=60.0))
        stats = run_episode(robot, client, LoopOptions(seed=seed), observer=Recorder())
        client.close()
    return rows, stats


def expert_trace(task: str, seed: int) -> tuple[list[tuple[float, float, float]], dict]:
    from tacforcing.sim import make_env, make_expert

    env = make_env(task, seed=seed, render=False)
    expert = make_expert(task, env)
    obs, info = env.reset(seed=seed)
    expert.reset()
    rows = []
    for _ in range(env.unwrapped.task.max_steps):
        action = expert.act(obs)
        obs, _, terminated, truncated, info = env.step(action)
        rows.append((float(action[RH_THUMB]), float(action[RH_INDEX]), _force(env, task)))
        if terminated or truncated:
            break
    hidden = dict(env.unwrapped.task.hidden)
    env.close()
    return rows, {"success": bool(info["success"]), "hidden": hidden}


def main(argv: Sequence[str] | None = None) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--task", choices=sorted(OBJECT), default="lift_can")
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--steps", default="0:200", help="first:last step shown")
    parser.add_argument(
        "--continuity-actions", type=int, default=None, help="sample with this chunk-start continuity C"
    )
    args = parser.parse_args(argv)
    first, last = (int(x) for x in args.steps.split(":"))
    ours, stats = policy_trace(args.checkpoint, args.task, args.seed, args.continuity_actions)
    theirs, expert = expert_trace(args.task, args.seed)
    hidden = expert["hidden"]
    print(
        f"{args.task} seed {args.seed}: {hidden['fill_mass']:.3f} kg poured in from step {hidden['fill_onset']:.0f}; "
        f"policy {'success' if stats.success else stats.failure} at step {stats.steps}, expert "
        f"{'success' if expert['success'] else 'failure'}"
    )
    print("step | policy thumb, index (mm) | force (N) | expert thumb, index (mm) | force (N)")
    for t in range(first, min(last, len(ours))):
        a = ours[t]
        e = theirs[t] if t < len(theirs) else (float("nan"),) * 3
        print(
            f"{t:4d} | {1e3 * a[0]:6.2f} {1e3 * a[1]:6.2f} | {a[2]:5.2f} | {1e3 * e[0]:6.2f} {1e3 * e[1]:6.2f} | {e[2]:5.2f}"
        )


if __name__ == "__main__":
    main()
