"""The serving process's log lines: plain text, or one JSON object a line (``--log-format json``).

Lines that concern a session carry ``session`` (and ``chunk``, ``block`` where known) as
``extra=`` fields; the JSON form puts them at the top level so log stores can index them.
"""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Iterable
from datetime import datetime, timezone

from tacforcing.client.redact import protect, quiet_chatty

SESSION_FIELDS = ("session", "chunk", "block")
TEXT_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        line = {
            "ts": datetime.fromtimestamp(record.created, timezone.utc).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "msg": record.getMessage(),
        }
        for name in SESSION_FIELDS:
            value = getattr(record, name, None)
            if value is not None:
                line[name] = value
        if record.exc_info:
            line["exc"] = self.formatException(record.exc_info)
        return json.dumps(line, default=str)


def configure_logging(level: str, fmt: str = "text", secrets: Iterable[str | None] = ()) -> None:
    """The root logger's one handler (stderr) in ``fmt`` ("text" or "json") at ``level``; the
    ``secrets`` (tokens) masked in every line; the transport libraries' frame dumps off below INFO."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter() if fmt == "json" else logging.Formatter(TEXT_FORMAT))
    protect([handler], secrets)
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level.upper())
    quiet_chatty(root.level)
