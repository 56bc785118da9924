"""A simulated robot whose task expert labels every state a policy drives it into (DAgger).

The expert runs beside the policy from the episode's first step. It is time-indexed and keeps its own
plan state; at its block boundaries it reacts to the observation the *policy's* commands led to —
the touch the policy actually meets — and its command at each step is that step's label. The
simulator executes the policy's command. A finished episode goes to ``sink`` as dataset arrays
(``sim_robot/dataset.py``): ``actions`` are the expert's labels, ``executed`` the policy's commands;
its info carries the closed-loop reaction latencies of both (:mod:`.reactions`).
An episode the control loop gave up before the task ended (blocks refused by the safety checks,
faults) is stored as failure ``aborted`` once the next one starts or :meth:`store_pending` is called:
its states are real and its labels hold. :meth:`close` drops a pending episode (an interrupted run).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from tacforcing.client.robots.base import Observation
from tacforcing.server.imitation.reactions import closed_loop_reactions
from tacforcing.sim.robot import SimRobot
from tacforcing.sim.spec import BLOCK

# (seed, arrays, info) of one finished episode
EpisodeSink = Callable[[int, dict[str, np.ndarray], dict[str, Any]], None]
STEP_ARRAYS = ("images", "proprio", "actions", "tactile", "executed")


class LabellingRobot(SimRobot):
    """:class:`SimRobot` plus the task's expert labelling each control step; images are rendered
    every step (the dataset keeps a frame per step; a chunk may start at any of them)."""

    def __init__(self, task: str, image_size: int, sink: EpisodeSink) -> None:
        super().__init__(task, image_size=image_size)
        from tacforcing.sim import make_expert

        self.expert = make_expert(task, self.env)
        self.sink = sink
        self.dropped = 0  # episodes pending at close (an interrupted run): not stored
        self._seed: int | None = None
        self._steps: dict[str, list[np.ndarray]] | None = None
        self._frames: dict[str, np.ndarray] | None = None

    def reset(self, seed: int | None = None) -> None:
        if seed is None:
            raise ValueError("a labelled episode needs a seed (it names the episode in the dataset)")
        self.store_pending()
        super().reset(seed)
        self.expert.reset()
        self.expert.corrections = []  # its reactions, for the closed-loop latency (.reactions)
        self._seed, self._frames = seed, None
        self._steps = {k: [] for k in STEP_ARRAYS}

    def _frames_now(self) -> dict[str, np.ndarray]:
        if self._frames is None:  # once per state: the chunk start and the record share the frames
            self._frames = self.env.unwrapped.camera_frames()
        return self._frames

    def observe(self) -> Observation:
        obs = self._current()
        return Observation(self._frames_now(), obs["proprio"], obs["instruction"])

    def apply(self, action: np.ndarray) -> None:
        obs, steps = self._current(), self._steps
        if steps is None:
            raise RuntimeError("call reset() before using the robot")
        steps["actions"].append(self.expert.act(obs))  # before the step: the expert's time is this one's
        steps["images"].append(np.stack([self._frames_now()[c] for c in self.spec.cameras]))
        steps["proprio"].append(obs["proprio"])
        steps["tactile"].append(obs["tactile"])
        steps["executed"].append(np.asarray(action, np.float32))
        super().apply(action)
        self._frames = None
        if self.status().done:
            self._finish()

    def store_pending(self) -> None:
        """Store the episode the control loop left before its task ended, as failure ``aborted``."""
        if self._steps and self._steps["actions"]:
            self.info = {**self.info, "success": False, "failure": "aborted"}
            self._finish()

    def close(self) -> None:
        self.dropped += int(bool(self._steps and self._steps["actions"]))
        self._steps = None
        super().close()

    def _finish(self) -> None:
        assert self._steps is not None and self._seed is not None
        arrays = {k: np.stack(v) for k, v in self._steps.items()}
        arrays["instruction"] = np.array(self._current()["instruction"])
        arrays["success"] = np.array(bool(self.info.get("success")))
        self._steps = None
        reactions = closed_loop_reactions(
            arrays["actions"], arrays["executed"], self.expert.corrections, BLOCK
        )
        self.sink(self._seed, arrays, {**self.info, "reactions": reactions})
