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
