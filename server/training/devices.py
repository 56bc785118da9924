"""Which device each training process uses, and its DDP backend: pure functions of the flags and
torchrun's environment (``WORLD_SIZE``, ``LOCAL_RANK``), testable without a GPU."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Placement:
    device: str  # torch device string of this process: "cpu", "cuda:1", ...
    world: int  # processes in the job (torchrun's WORLD_SIZE; 1 without torchrun)
    local_rank: int  # this process's index on its node (torchrun's LOCAL_RANK)

    @property
    def cuda_index(self) -> int | None:
        """The CUDA device index to make current (None for CPU)."""
        if not self.device.startswith("cuda"):
            return None
        return int(self.device.split(":", 1)[1]) if ":" in self.device else 0

    @property
    def backend(self) -> str:
        """nccl for CUDA tensors, gloo for CPU ones (by the device trained on, not the host's GPUs)."""
        return "nccl" if self.cuda_index is not None else "gloo"


def placement(device: str, env: Mapping[str, str] | None = None) -> Placement:
    """``--device`` for this process: under torchrun a bare ``cuda`` becomes ``cuda:LOCAL_RANK`` (one
    GPU per rank); ``cuda:N`` and ``cpu`` are kept as given."""
    env = os.environ if env is None else env
    world, local_rank = int(env.get("WORLD_SIZE") or 1), int(env.get("LOCAL_RANK") or 0)
    if device == "cuda" and world > 1:
        device = f"cuda:{local_rank}"
    return Placement(device, world, local_rank)
