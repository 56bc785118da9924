"""Batch-invariant inference: a session's numbers do not depend on which other sessions share its batch.

A GEMM kernel picks its blocking (and so its summation order) from the matrix sizes, and a batch of
b sessions is a b-times taller matrix than one session: the same row comes out a few ulp apart
(measured: up to 3.6e-7 on a block). Here every per-session matrix keeps its own size whatever the
batch: linear layers of the expert and of the touch projection run as batched GEMMs of per-session
matrices (``baddbmm``, one product per session, the same shape alone or in a batch of 32), and the
context encoder (once per chunk) runs one session at a time. Training never takes these paths.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn


def linear(layer: nn.Linear, x: torch.Tensor, invariant: bool) -> torch.Tensor:
    """``layer(x)`` for x (b, n, in); with ``invariant`` one GEMM per sample (same shape at any b)."""
    if not invariant:
        return layer(x)
    weight = _transposed(layer).expand(x.shape[0], -1, -1)
    if layer.bias is None:
        return torch.bmm(x, weight)
    return torch.baddbmm(layer.bias.expand(x.shape[0], 1, -1), x, weight)


def _transposed(layer: nn.Linear) -> torch.Tensor:
    """The layer's weight transposed into its own contiguous (in, out) copy, made once per weight
    version: batched GEMMs over a strided transpose run up to 2x slower on this CPU."""
    w = layer.weight
    key = (w.data_ptr(), w._version, w.device)
    cached = layer.__dict__.get("_invariant_wt")
    if cached is None or cached[0] != key:
        cached = (key, w.detach().t().contiguous())
        layer.__dict__["_invariant_wt"] = cached
    return cached[1]


def per_sample(fn: Callable[..., torch.Tensor], *inputs: torch.Tensor) -> torch.Tensor:
    """``fn`` over the batch one sample at a time, concatenated (the result a lone sample gets), on
    one torch thread: the server runs large calls on several (serving/threads.py), and the context
    encoder's products on one sample came out up to 4.8e-7 apart at 2 threads (the expert's
    per-sample ``baddbmm`` and the convolutions did not move)."""
    threads = torch.get_num_threads()
    if threads != 1:
        torch.set_num_threads(1)
    try:
        if inputs[0].shape[0] == 1:
            return fn(*inputs)
        return torch.cat([fn(*(x[i : i + 1] for x in inputs)) for i in range(inputs[0].shape[0])])
    finally:
        if threads != 1:
            torch.set_num_threads(threads)
