"""Instructions as the model reads them: UTF-8 bytes, shifted by one so that 0 pads."""

from __future__ import annotations

from collections.abc import Sequence

import torch


def encode_instructions(texts: Sequence[str], max_bytes: int) -> torch.Tensor:
    """UTF-8 bytes shifted by one (0 is padding), truncated to ``max_bytes``: (len(texts), max_bytes) long."""
    out = torch.zeros(len(texts), max_bytes, dtype=torch.long)
    for row, text in enumerate(texts):
        data = text.encode("utf-8")[:max_bytes]
        if data:
            out[row, : len(data)] = torch.tensor(list(data), dtype=torch.long) + 1
    return out


def decode_instructions(tokens: torch.Tensor) -> list[str]:
    """The inverse of :func:`encode_instructions` (a byte cut mid-character is dropped): the text a
    pretrained backbone's own tokenizer reads."""
    return [bytes(int(v) - 1 for v in row if v > 0).decode("utf-8", errors="ignore") for row in tokens]
