"""Transports an evaluation can run over: the client's registry plus the in-process core (light module)."""

from __future__ import annotations

from tacforcing.client.transports import TRANSPORTS

INPROC = "inproc"  # the server core called directly, no wire
EVAL_TRANSPORTS = (INPROC, *TRANSPORTS)
