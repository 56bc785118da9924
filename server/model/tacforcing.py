"""TacForcing: context encoder + tactile encoder + streaming action expert.

Two public faces, in the openpi style: ``compute_loss(batch)`` for training (paper section 3.3) and
streaming sampling split into ``start`` and ``step`` on an explicit :class:`StreamState`.
``sample_reference`` runs the whole schedule in one loop without any cache: the offline reference
that streaming must equal.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from tacforcing.server.model import schedule
from tacforcing.server.model.config import ModelConfig
from tacforcing.server.model.continuity import Anchor, pull
from tacforcing.server.model.encoders import TactileEncoder, build_context_encoder
from tacforcing.server.model.expert import KV, StreamingActionExpert
from tacforcing.server.model.invariant import per_sample
from tacforcing.server.model.masks import expert_mask
from tacforcing.server.model.objective import training_targets, unfinished_position_loss
from tacforcing.server.model.state import StreamState


@dataclass
class ContextInputs:
    """Model-ready context: images (b, cams, 3, h, w) in [0, 1], proprio (b, state_dim): the
    normalised state of ``NormStats.model_state``, instruction (b, L) byte tokens; ``features``: a frozen backbone's output for these images and
    instruction, precomputed (training from a feature cache), used instead of running it again."""

    images: torch.Tensor
    proprio: torch.Tensor
    instruction: torch.Tensor
    features: torch.Tensor | None = None


class TacForcingModel(nn.Module):
    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.context_encoder = build_context_encoder(config)
        self.tactile_encoder = TactileEncoder(config) if config.uses_tactile else None
        self.expert = StreamingActionExpert(config)

    @property
    def batch_invariant(self) -> bool:
        """Inference whose every session's numbers are those it gets alone (:mod:`.invariant`)."""
        return self.expert.batch_invariant

    @batch_invariant.setter
    def batch_invariant(self, on: bool) -> None:
        self.expert.batch_invariant = on
        if self.tactile_encoder is not None:
            self.tactile_encoder.batch_invariant = on

    # ----------------------------------------------------------------- building blocks
    def encode_context(self, ctx: ContextInputs) -> torch.Tensor:
        if ctx.features is not None:
            return self.context_encoder.from_features(ctx.features, ctx.proprio)
        if self.batch_invariant:
            return per_sample(self.context_encoder, ctx.images, ctx.proprio, ctx.instruction)
        return self.context_encoder(ctx.images, ctx.proprio, ctx.instruction)

    def tactile_kv(self, maps: torch.Tensor | None) -> list[KV] | None:
        """Encode touch (b, M, C, h, w) once and project it to every layer's keys/values."""
        if self.tactile_encoder is None or maps is None:
            return None
        return self.expert.cond_kv(self.tactile_encoder(maps))

    def velocity(
        self, actions: torch.Tensor, steps: torch.Tensor, prefix_kv: list[KV], tactile_kv: list[KV] | None
    ) -> torch.Tensor:
        """v_θ at progress ``steps`` (b,) with τ = λ(steps) and the mask of k*(steps)."""
        cfg = self.config
        tau = schedule.positions_per_block(cfg, schedule.block_flow_times(cfg, steps)).float()
        mask = expert_mask(cfg, schedule.next_block(cfg, steps), prefix_kv[0][0].shape[2])
        cond = [prefix_kv] + ([tactile_kv] if tactile_kv is not None else [])
        return self.expert(actions, tau, cond, mask)

    # ----------------------------------------------------------------- training
    def forward(
        self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Training forward = ``compute_loss`` (so DistributedDataParallel can wrap the model)."""
        return self.compute_loss(batch, generator)

    def compute_loss(
        self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Paper eq. 7. ``batch``: images, proprio, instruction, actions (b, H, d_a) normalised and
        tactile (b, K, M, C, h, w) — the frame observed after each executed block, index 0 = initial.

        Per sample: the squared error summed over action dims, averaged over the unfinished
        positions U(p) (|U(p)| ≥ B always); then averaged over the batch. Also returns the per-block
        mean loss (b-weighted over samples where that block is active) for validation curves.
        """
        cfg, actions = self.config, batch["actions"]
        b, dev = actions.shape[0], actions.device
        p = torch.rand(b, generator=generator, device=dev) ** cfg.progress_power
        noise = torch.randn(actions.shape, generator=generator, device=dev)
        t = training_targets(cfg, actions, noise, p)
        touch = self._training_touch(batch.get("tactile"), t.k_star)
        ctx = ContextInputs(
            batch["images"], batch["proprio"], batch["instruction"], batch.get("context_features")
        )
        prefix_kv = self.expert.cond_kv(self.encode_context(ctx))
        pred = self.velocity(t.noisy, t.steps, prefix_kv, self.tactile_kv(touch))
        loss = unfinished_position_loss(pred, t.velocity, t.active)
        with torch.no_grad():
            err = ((pred - t.velocity) ** 2).sum(-1) * t.active
            per_block = err.view(b, cfg.num_blocks, cfg.block_size).sum((0, 2))
            counts = t.active.view(b, cfg.num_blocks, cfg.block_size).sum((0, 2))
        return loss, {"per_block": per_block / counts.clamp(min=1)}

    def _training_touch(self, frames: torch.Tensor | None, k_star: torch.Tensor) -> torch.Tensor | None:
        if not self.config.uses_tactile:
            return None
        if frames is None:
            raise ValueError(f"mode {self.config.mode!r} needs batch['tactile'] (b, K, M, C, h, w)")
        index = torch.zeros_like(k_star) if self.config.tactile_source == "initial" else k_star - 1
        return frames[torch.arange(frames.shape[0], device=frames.device), index]

    # ----------------------------------------------------------------- streaming inference
    @torch.no_grad()
    def start(
        self,
        ctx: ContextInputs,
        tactile: torch.Tensor | None,
        noise: torch.Tensor,
        anchor: Anchor | None = None,
    ) -> tuple[StreamState, torch.Tensor]:
        """Encode the context once, cache its keys/values, advance until block 1 is finished.

        ``noise`` (b, H, d_a) is the initial block state ε (draw it from a seeded generator). A
        synchronous expert runs the whole schedule here; its later blocks are then already final.
        ``anchor``: chunk-start continuity (:mod:`.continuity`), kept for the chunk's later steps.
        """
        cfg = self.config
        state = self.open_chunk(ctx, tactile, noise, anchor)
        todo = cfg.total_steps if cfg.synchronous else cfg.steps_per_block
        return self._finish_block(self.advance(state, todo))

    @torch.no_grad()
    def open_chunk(
        self,
        ctx: ContextInputs,
        tactile: torch.Tensor | None,
        noise: torch.Tensor,
        anchor: Anchor | None = None,
    ) -> StreamState:
        """A chunk's state before its first sampling step: context and touch keys/values cached."""
        b = noise.shape[0]
        return StreamState(
            actions=noise,
            steps=torch.zeros(b, dtype=torch.long, device=noise.device),
            next_block=torch.ones(b, dtype=torch.long, device=noise.device),
            prefix_kv=self.expert.cond_kv(self.encode_context(ctx)),
            tactile_kv=self.tactile_kv(tactile),
            anchor=anchor,
        )

    @torch.no_grad()
    def start_and_step(
        self, opened: StreamState, running: StreamState, tactile: torch.Tensor | None
    ) -> tuple[StreamState, torch.Tensor]:
        """Chunk starts (``opened``, from :meth:`open_chunk`) and pushes (``running``, with their
        fresh touch) of other sessions in one expert pass: the starts' state and block 1 first,
        then the pushes' next blocks, as :meth:`start` and :meth:`step` give them one by one.
        Streaming modes only: in them a start's first block takes the S steps a push takes."""
        cfg = self.config
        if cfg.synchronous:
            raise ValueError("a synchronous expert starts with the whole schedule: start and step apart")
        if bool((running.next_block > cfg.num_blocks).any()):
            raise ValueError("chunk already finished: start a new chunk")
        if cfg.tactile_source == "refreshed":
            running = running.replace(tactile_kv=self.tactile_kv(tactile))
        both = StreamState.stack([opened, running])
        return self._finish_block(self.advance(both, cfg.steps_per_block))

    @torch.no_grad()
    def step(self, state: StreamState, tactile: torch.Tensor | None) -> tuple[StreamState, torch.Tensor]:
        """Refresh touch (streaming modes), run S more sampling steps, return the next finished block.

        Works on a batch of sessions at different blocks of their chunks (per-sample flow times and
        masks). A synchronous expert only hands out its next, already final, block.
        """
        cfg = self.config
        if bool((state.next_block > cfg.num_blocks).any()):
            raise ValueError("chunk already finished: start a new chunk")
        if cfg.synchronous:
            return self._finish_block(state)
        if cfg.tactile_source == "refreshed":
            state = state.replace(tactile_kv=self.tactile_kv(tactile))
        return self._finish_block(self.advance(state, cfg.steps_per_block))

    def advance(self, state: StreamState, num_steps: int) -> StreamState:
        """Euler steps of the block schedule; finished and not-yet-started blocks do not move."""
        actions, steps = state.actions, state.steps
        for _ in range(num_steps):
            v = self.velocity(actions, steps, state.prefix_kv, state.tactile_kv)
            actions = self._euler(actions, steps, v, state.anchor)
            steps = steps + 1
        return state.replace(actions=actions, steps=steps)

    def _euler(
        self, actions: torch.Tensor, steps: torch.Tensor, v: torch.Tensor, anchor: Anchor | None
    ) -> torch.Tensor:
        """One sampling step from progress ``steps`` to ``steps + 1`` (then continuity's pull)."""
        cfg = self.config
        lam_next = schedule.block_flow_times(cfg, steps + 1)
        delta = schedule.positions_per_block(cfg, lam_next - schedule.block_flow_times(cfg, steps))
        actions = actions + delta.float().unsqueeze(-1) * v
        if anchor is None:
            return actions
        return pull(anchor, actions, schedule.positions_per_block(cfg, lam_next).float(), delta > 0)

    def _finish_block(self, state: StreamState) -> tuple[StreamState, torch.Tensor]:
        """Hand out block ``next_block`` of every sample: (b, B, d_a)."""
        cfg = self.config
        blocks = state.actions.view(state.batch_size, cfg.num_blocks, cfg.block_size, cfg.action_dim)
        rows = torch.arange(state.batch_size, device=blocks.device)
        out = blocks[rows, state.next_block - 1].clone()
        return state.replace(next_block=state.next_block + 1), out

    # ----------------------------------------------------------------- offline reference
    @torch.no_grad()
    def sample_reference(
        self,
        ctx: ContextInputs,
        tactile_frames: torch.Tensor | None,
        noise: torch.Tensor,
        anchor: Anchor | None = None,
    ) -> torch.Tensor:
        """Whole schedule in one loop, recomputing context and touch keys/values at every step.

        ``tactile_frames`` (b, K, M, C, h, w): frame k−1 is what the robot felt before block k.
        Returns the full chunk (b, H, d_a) — streaming ``start`` + K−1 ``step`` must reproduce it.
        """
        cfg, actions = self.config, noise
        b = noise.shape[0]
        for n in range(cfg.total_steps):
            steps = torch.full((b,), n, dtype=torch.long, device=noise.device)
            frame = None
            if cfg.uses_tactile:
                index = 0 if cfg.tactile_source == "initial" else int(schedule.next_block(cfg, steps)[0]) - 1
                frame = tactile_frames[:, index]
            prefix_kv = self.expert.cond_kv(self.encode_context(ctx))
            v = self.velocity(actions, steps, prefix_kv, self.tactile_kv(frame))
            actions = self._euler(actions, steps, v, anchor)
        return actions
