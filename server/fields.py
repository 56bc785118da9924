"""Option fields that several server commands share, each written once (light: no torch here)."""

from __future__ import annotations

from dataclasses import field
from typing import Any

DEVICE = "cpu"  # torch device of every command that runs a model


def device_field() -> Any:
    """``--device``: where the model runs."""
    return field(default=DEVICE, metadata={"help": "torch device: cpu | cuda | cuda:N"})


def json_field(help: str = "also write the figures to this JSON file") -> Any:
    """``--json``: an optional output file."""
    return field(default=None, metadata={"help": help})


def torch_threads_field(default: int = 1) -> Any:
    """``--torch-threads``: torch intra-op threads, set before torch starts its pool (client/threads.py)."""
    return field(
        default=default,
        metadata={"min": 1, "help": "torch intra-op threads (idle ones sleep: OMP_WAIT_POLICY=PASSIVE)"},
    )
