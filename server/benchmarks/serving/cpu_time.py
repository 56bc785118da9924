"""CPU seconds a process has used (all its threads, user + system): what a capacity level cost the
server and the robots' side, per reply, beside what it cost in wall time."""

from __future__ import annotations

import os
import time
from pathlib import Path

_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def process_cpu_s(pid: int) -> float | None:
    """utime + stime of process ``pid`` from /proc (None where there is no /proc, or no such
    process). Fields 14 and 15 of /proc/PID/stat, counted after the ``)`` that ends the command
    name, which may itself hold spaces."""
    try:
        return cpu_from_stat(Path(f"/proc/{pid}/stat").read_text())
    except OSError:
        return None


def cpu_from_stat(text: str) -> float:
    """utime + stime in seconds from the text of a /proc/PID/stat file."""
    fields = text[text.rindex(")") + 2 :].split()  # fields[0] is field 3, the state
    return (int(fields[11]) + int(fields[12])) / _TICKS


class CpuMeter:
    """CPU seconds used by this process and by ``pid`` between construction and :meth:`read`."""

    def __init__(self, pid: int | None) -> None:
        self.pid = pid
        self._own = time.process_time()
        self._server = process_cpu_s(pid) if pid is not None else None

    def read(self) -> tuple[float, float | None]:
        """(this process's CPU seconds, ``pid``'s or None) since construction."""
        own = time.process_time() - self._own
        if self._server is None or self.pid is None:
            return own, None
        now = process_cpu_s(self.pid)
        return own, None if now is None else now - self._server
