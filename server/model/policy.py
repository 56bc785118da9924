"""The numpy-facing policy that the server drives: raw observations in, robot actions out.

It normalises proprio, converts camera frames, draws the initial noise from a per-session seed
(on the CPU, so a session replays bit for bit on any device) and un-normalises the blocks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tacforcing.server.model import schedule
from tacforcing.server.model.config import ModelConfig
from tacforcing.server.model.continuity import Anchor, make_anchor
from tacforcing.server.model.device import check_device
from tacforcing.server.model.instructions import encode_instructions
from tacforcing.server.model.normalization import NormStats
from tacforcing.server.model.state import StreamState
from tacforcing.server.model.tacforcing import ContextInputs, TacForcingModel

# {"images": {cam: uint8 (h, w, 3)}, "proprio": (d_s,), "instruction": str, optional "last_action": (d_a,)}
Observation = Mapping[str, Any]


class TacForcingPolicy:
    def __init__(
        self, model: TacForcingModel, norm: NormStats, device: str = "cpu", model_id: str = "random"
    ) -> None:
        if model.config.relative_actions != norm.relative:
            raise ValueError(
                "relative_actions needs offset statistics in the normalisation (and absolute actions none)"
            )
        self.device = check_device(device)
        self.model = model.to(self.device).eval()
        self.norm = norm
        self.model_id = model_id
        self._flow_times: dict[tuple[int, int], tuple[float, ...]] = {}

    @classmethod
    def from_pretrained(
        cls, path: str | Path, device: str = "cpu", **config_changes: Any
    ) -> TacForcingPolicy:
        """The policy of the checkpoint folder ``path`` (what ``tacforcing train`` writes to
        ``RUN/checkpoint``; a run folder gets a hint). ``config_changes``: sampling choices the weights
        do not fix, e.g. ``steps_per_block=4``."""
        from tacforcing.server.model.checkpoint import find_checkpoint, load_checkpoint, model_id

        folder = find_checkpoint(path)
        check_device(device)  # before the weights load
        model, norm, _ = load_checkpoint(folder, device, **config_changes)
        return cls(model, norm, device, model_id=model_id(folder))

    @property
    def config(self) -> ModelConfig:
        return self.model.config

    # ---------------------------------------------------------------- conversions
    def context_inputs(self, observations: Sequence[Observation]) -> ContextInputs:
        cfg = self.config
        images = np.stack([np.stack([obs["images"][cam] for cam in cfg.cameras]) for obs in observations])
        images_t = torch.from_numpy(images).to(self.device).permute(0, 1, 4, 2, 3).float() / 255.0
        proprio = np.stack(
            [
                self.norm.model_state(
                    np.asarray(o["proprio"], np.float32), o.get("last_action"), cfg.last_action_input
                )
                for o in observations
            ]
        )
        text = encode_instructions([str(o["instruction"]) for o in observations], cfg.max_instruction_bytes)
        return ContextInputs(images_t, torch.from_numpy(proprio).to(self.device), text.to(self.device))

    def _touch(self, tactiles: Sequence[np.ndarray] | None) -> torch.Tensor | None:
        if not self.config.uses_tactile or tactiles is None:
            return None
        return torch.from_numpy(np.stack([np.asarray(t, np.float32) for t in tactiles])).to(self.device)

    def initial_noise(self, seeds: Sequence[int]) -> torch.Tensor:
        cfg = self.config
        draws = [
            torch.randn((cfg.horizon, cfg.action_dim), generator=torch.Generator().manual_seed(int(s)))
            for s in seeds
        ]
        return (torch.stack(draws) * cfg.noise_scale).to(self.device)

    def _actions(self, block: torch.Tensor, state: StreamState) -> np.ndarray:
        references = None if state.reference is None else state.reference.numpy()
        return self.norm.unnormalize_chunk(block.float().cpu().numpy(), references)

    def _references(self, observations: Sequence[Observation]) -> torch.Tensor | None:
        """Relative actions: what each chunk is written against (the last commanded action)."""
        if not self.config.relative_actions:
            return None
        return torch.from_numpy(np.stack([self.norm.reference(o.get("last_action")) for o in observations]))

    def anchor(self, observations: Sequence[Observation], noise: torch.Tensor) -> Anchor | None:
        """Chunk-start continuity's pull toward each observation's ``last_action`` (None when off)."""
        if not self.config.continuity_actions:
            return None
        last = [o.get("last_action") for o in observations]
        targets = np.zeros((len(last), self.config.action_dim), np.float32)
        for i, action in enumerate(last):
            if action is not None:
                action = np.asarray(action, np.float32)
                targets[i] = self.norm.normalize_chunk(action[None], action)[0]
        present = torch.tensor([a is not None for a in last])
        return make_anchor(self.config, noise, torch.from_numpy(targets), present)

    # ---------------------------------------------------------------- streaming API
    def start_batch(
        self, observations: Sequence[Observation], tactiles: Sequence[np.ndarray] | None, seeds: Sequence[int]
    ) -> tuple[list[StreamState], np.ndarray]:
        """Start a chunk for each session: states and block 1 of each, (b, B, d_a) robot units."""
        noise = self.initial_noise(seeds)
        state, block = self.model.start(
            self.context_inputs(observations), self._touch(tactiles), noise, self.anchor(observations, noise)
        )
        state = state.replace(reference=self._references(observations))
        return state.split(), self._actions(block, state)

    def step_batch(
        self, states: Sequence[StreamState], tactiles: Sequence[np.ndarray] | None
    ) -> tuple[list[StreamState], np.ndarray]:
        """One push for each session (possibly at different blocks): new states, next blocks."""
        stacked = StreamState.stack(list(states))
        state, block = self.model.step(stacked, self._touch(tactiles))
        state = state.replace(reference=stacked.reference)
        return state.split(), self._actions(block, state)

    @property
    def mixes_starts_and_steps(self) -> bool:
        """Whether :meth:`start_step_batch` can serve chunk starts and pushes in one expert pass."""
        return not self.config.synchronous

    def start_step_batch(
        self,
        observations: Sequence[Observation],
        start_tactiles: Sequence[np.ndarray] | None,
        seeds: Sequence[int],
        states: Sequence[StreamState],
        step_tactiles: Sequence[np.ndarray] | None,
    ) -> tuple[list[StreamState], np.ndarray, list[StreamState], np.ndarray]:
        """:meth:`start_batch` of some sessions and :meth:`step_batch` of others in one expert
        pass (streaming modes): (start states, block 1 of each, push states, their next blocks)."""
        noise = self.initial_noise(seeds)
        opened = self.model.open_chunk(
            self.context_inputs(observations),
            self._touch(start_tactiles),
            noise,
            self.anchor(observations, noise),
        )
        opened = opened.replace(reference=self._references(observations))
        state, block = self.model.start_and_step(
            opened, StreamState.stack(list(states)), self._touch(step_tactiles)
        )
        actions, split, n = self._actions(block, state), state.split(), len(observations)
        return split[:n], actions[:n], split[n:], actions[n:]

    def unfinished_flow_times(self, state: StreamState, block_index: int) -> tuple[float, ...]:
        """λ of blocks ``block_index + 1 … K`` of one session's ``state`` (what a block reply reports)."""
        steps = state.steps[:1].cpu()
        key = (int(steps[0]), block_index)
        if key not in self._flow_times:  # a handful of values per config: computed once each
            lam = schedule.block_flow_times(self.config, steps)[0]
            self._flow_times[key] = tuple(float(x) for x in lam[block_index:])
        return self._flow_times[key]

    def session_bytes(self) -> int:
        """Bytes one session retains between blocks (its state after a chunk start and the block
        sent), measured on a fake observation: the session store's memory estimate."""
        obs, tactile = fake_observation(self.config, np.random.default_rng(0))
        state, block = self.start(obs, tactile if self.config.uses_tactile else None, seed=0)
        return state.nbytes() + block.nbytes

    def start(
        self, observation: Observation, tactile: np.ndarray | None, seed: int
    ) -> tuple[StreamState, np.ndarray]:
        states, blocks = self.start_batch([observation], None if tactile is None else [tactile], [seed])
        return states[0], blocks[0]

    def step(self, state: StreamState, tactile: np.ndarray | None) -> tuple[StreamState, np.ndarray]:
        states, blocks = self.step_batch([state], None if tactile is None else [tactile])
        return states[0], blocks[0]


def random_policy(config: ModelConfig, seed: int = 0, device: str = "cpu") -> TacForcingPolicy:
    """An untrained policy of ``config`` (for tests and benchmarks: ``serve --random-init``)."""
    torch.manual_seed(seed)
    model = TacForcingModel(config)
    norm = NormStats.identity(config.action_dim, config.proprio_dim)
    if config.relative_actions:
        norm = dataclasses.replace(norm, offset_mean=norm.action_mean, offset_std=norm.action_std)
    return TacForcingPolicy(
        model,
        norm,
        device,
        model_id=f"random-{config.mode}-{seed}",
    )


def fake_observation(config: ModelConfig, rng: np.random.Generator) -> tuple[dict, np.ndarray]:
    """A random observation and tactile frame of the right shapes (tests, benchmarks)."""
    h, w = config.image_size
    obs = {
        "images": {cam: rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for cam in config.cameras},
        "proprio": rng.standard_normal(config.proprio_dim).astype(np.float32),
        "instruction": "lift the can",
    }
    tactile = (
        rng.random((config.num_fingertips, config.tactile_channels, *config.tactile_size)) * 1e-3
    ).astype(np.float32)
    return obs, tactile
