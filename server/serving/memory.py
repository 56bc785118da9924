"""The session store's memory budget: what all sessions' retained state (the cached prefix K/V, the
partially denoised blocks, the last reply) may take, so a server refuses new sessions before it runs
out of device memory. Measured once at start; torch is imported only when the device is CUDA."""

from __future__ import annotations

from pathlib import Path

AUTO_FRACTION = 0.5  # of the memory free at start, when no budget is given


def available_bytes_from_meminfo(text: str) -> int:
    """``MemAvailable`` of a /proc/meminfo text, bytes."""
    for line in text.splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) * 1024
    raise ValueError("no MemAvailable line in /proc/meminfo")


def free_bytes(device: str) -> int:
    """Free memory where sessions' tensors live: the GPU's for ``cuda[:N]``, the host's otherwise."""
    if device.startswith("cuda"):
        import torch

        return int(torch.cuda.mem_get_info(torch.device(device))[0])
    return available_bytes_from_meminfo(Path("/proc/meminfo").read_text())


def session_budget(budget_mb: float, device: str) -> int:
    """``budget_mb`` MiB, or (0) a fraction of the memory free on ``device`` now."""
    if budget_mb > 0:
        return int(budget_mb * (1 << 20))
    return int(free_bytes(device) * AUTO_FRACTION)
