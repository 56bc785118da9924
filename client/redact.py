"""Credentials never reach a log line: a filter on the process's log handlers that masks them.

The libraries under our transports log what they see at DEBUG (websockets logs every request
header, openpi's ``Authorization: Api-Key …`` among them); masking at the handler covers every
logger, ours and theirs, whatever the level.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable

MASK = "***"
# Loggers that write whole requests and frames at DEBUG: their chatter stays at INFO and above.
CHATTY = ("websockets", "hpack", "urllib3")


class Redact(logging.Filter):
    """Replaces each secret in a record's message (and traceback text) with ``***``."""

    def __init__(self, secrets: Iterable[str | None] = ()) -> None:
        super().__init__()
        self.secrets: set[str] = set()
        self.add(secrets)

    def add(self, secrets: Iterable[str | None]) -> None:
        self.secrets |= {s for s in secrets if s}

    def filter(self, record: logging.LogRecord) -> bool:
        if not self.secrets:
            return True
        message = record.getMessage()
        clean = self._mask(message)
        if clean != message:
            record.msg, record.args = clean, None
        if record.exc_info and not record.exc_text:
            record.exc_text = logging.Formatter().formatException(record.exc_info)
        if record.exc_text:
            record.exc_text = self._mask(record.exc_text)
        return True

    def _mask(self, text: str) -> str:
        for secret in sorted(self.secrets, key=len, reverse=True):
            text = text.replace(secret, MASK)
        return text


def protect(handlers: Iterable[logging.Handler], secrets: Iterable[str | None]) -> Redact:
    """Mask ``secrets`` on every one of ``handlers`` (one shared filter, more secrets may follow)."""
    found = [f for h in handlers for f in h.filters if isinstance(f, Redact)]
    shared = found[0] if found else Redact()
    shared.add(secrets)
    for handler in handlers:
        if shared not in handler.filters:
            handler.addFilter(shared)
    return shared


def quiet_chatty(level: int) -> None:
    """Request/frame dumps of the transport libraries only from INFO up, whatever ``level`` says."""
    for name in CHATTY:
        logging.getLogger(name).setLevel(max(level, logging.INFO))
