"""One openpi connection as one session: observation dicts in, ``{"actions": (B, d_a)}`` blocks out.

openpi's client calls ``infer(obs)`` and expects an action chunk back; ``ActionChunkBroker(policy,
action_horizon=B)`` plays it step by step and calls ``infer`` again when it runs out. Here the
first ``infer`` (and the first one after a chunk's last block, or one carrying ``"reset": True``)
starts a chunk and returns block 1; every other one pushes the observation's touch and returns the
next block. The observation layout (keys flat with "/" or nested dicts, openpi style):

  observation/images/<camera>  uint8 (h, w, 3) RGB, exactly the cameras of the server info
  observation/state            float (d_s,) proprioception (any float width: cast to float32)
  observation/tactile          float (M, C, h, w) fingertip maps, physical units (cast to float32)
  prompt                       str, the instruction, required to start a chunk ("" says: none) (cut
                               to the model's limit, as our own client does)
  seed                         int, optional: the chunk's noise seed (a chunk then replays exactly)
  reset                        bool, optional: start a new chunk with this observation

Any other key is refused (a misspelt ``promt`` would otherwise run a multi-task model with no
instruction), with the closest known key named.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from tacforcing.client.errors import closest
from tacforcing.client.protocol.errors import invalid
from tacforcing.client.protocol.messages import Block, PushTactile, Request, StartChunk

log = logging.getLogger(__name__)
IMAGES, STATE, TACTILE, PROMPT = "observation/images/", "observation/state", "observation/tactile", "prompt"
KEYS = (STATE, TACTILE, PROMPT, "seed", "reset")  # beside IMAGES + camera


def check_keys(obs: dict[str, Any]) -> None:
    """INVALID_ARGUMENT naming the first key that is none of ours (and the key it may have meant)."""
    for key in obs:
        if key not in KEYS and not key.startswith(IMAGES):
            guess = closest(key, KEYS)
            hint = f": did you mean {guess!r}?" if guess else ""
            raise invalid(f"unknown key {key!r}{hint} (known: {', '.join(KEYS)}, {IMAGES}<camera>)")


def flatten(obs: dict, prefix: str = "") -> dict[str, Any]:
    """``{"observation": {"state": x}}`` and ``{"observation/state": x}`` alike, as flat keys."""
    out: dict[str, Any] = {}
    for key, value in obs.items():
        if not isinstance(key, str):
            raise invalid(f"observation keys must be strings, got {type(key).__name__}")
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "/"))
        else:
            out[name] = value
    return out


def _float32(name: str, value: object) -> np.ndarray | None:
    """Float arrays of any width as float32 (numpy's default float64 state is common in openpi
    robots); anything else goes through unchanged, for the core's validation to name."""
    if value is None:
        return None
    if not isinstance(value, np.ndarray):
        raise invalid(f"{name}: expected an ndarray, got {type(value).__name__}")
    return value.astype(np.float32) if value.dtype.kind == "f" and value.dtype != np.float32 else value


def _images(obs: dict[str, Any]) -> dict[str, Any]:
    return {key[len(IMAGES) :]: value for key, value in obs.items() if key.startswith(IMAGES)}


def _seed(obs: dict[str, Any]) -> int | None:
    seed = obs.get("seed")
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise invalid(f"seed: expected an int, got {type(seed).__name__}")
    return int(seed)


@dataclass
class OpenpiSession:
    """What one connection remembers: its session id, the last sequence number, the chunk."""

    max_instruction_bytes: int
    session_id: str = ""
    sequence: int = 0
    chunk_id: int = 0
    chunk_done: bool = True  # no chunk in progress: the next infer starts one
    warned_prompt: bool = False

    def request(self, raw_obs: object) -> Request:
        """The request the next ``infer(obs)`` stands for."""
        if not isinstance(raw_obs, dict):
            raise invalid("an openpi request is a map of observation keys")
        obs = flatten(raw_obs)
        check_keys(obs)
        self.sequence += 1
        tactile = _float32(TACTILE, obs.get(TACTILE))
        if self.chunk_done or obs.get("reset") is True:
            if PROMPT not in obs:
                raise invalid(f"{PROMPT}: required to start a chunk (the task's instruction; '' for none)")
            prompt = obs[PROMPT]
            if not isinstance(prompt, str):
                raise invalid(f"{PROMPT}: expected a string")
            prompt = self._fit(prompt)
            proprio = _float32(STATE, obs.get(STATE))
            if proprio is None:
                raise invalid(f"{STATE}: required to start a chunk")
            return StartChunk(
                self.session_id, self.sequence, _images(obs), proprio, prompt, tactile, _seed(obs)
            )
        return PushTactile(self.session_id, self.sequence, self.chunk_id, tactile)

    def _fit(self, prompt: str) -> str:
        """openpi clients do not read our limits: cut a long prompt at a character boundary, once said."""
        raw = prompt.encode("utf-8")
        if len(raw) <= self.max_instruction_bytes:
            return prompt
        if not self.warned_prompt:
            log.warning(
                "prompt is %d UTF-8 bytes, the model takes %d: truncated",
                len(raw),
                self.max_instruction_bytes,
            )
            self.warned_prompt = True
        return raw[: self.max_instruction_bytes].decode("utf-8", errors="ignore")

    def advance(self, block: Block) -> dict[str, Any]:
        """Remember where the session is; the reply openpi's client and ActionChunkBroker expect."""
        self.session_id, self.chunk_id, self.chunk_done = block.session_id, block.chunk_id, block.last_block
        return {
            "actions": np.asarray(block.actions, np.float32),  # (B, d_a): the broker plays its rows
            "session_id": block.session_id,
            "chunk_id": block.chunk_id,
            "block_index": block.block_index,
            "last_block": block.last_block,
            "seed": block.seed,
            "server_timing": {
                "infer_ms": block.timing.total_us / 1000,
                "compute_ms": block.timing.compute_us / 1000,
                "queue_ms": block.timing.queue_us / 1000,
                "batch_size": block.timing.batch_size,
            },
        }
