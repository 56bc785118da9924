"""A progress line with an ETA for long commands (collect, train, eval): tqdm when it is installed,
otherwise a plain line on stderr — every ``every`` items, or every 5 % when ``every`` is 0."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min``: short enough for a progress line."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    def __init__(
        self,
        total: int,
        initial: int = 0,
        enabled: bool = True,
        unit: str = "it",
        every: int = 0,
        stream: TextIO | None = None,
    ) -> None:
        self.total, self.n, self.enabled, self.unit, self.every = total, initial, enabled, unit, every
        self.stream = stream
        self._bar = None
        self._last_pct = -1
        self._start, self._initial = time.monotonic(), initial
        if enabled and stream is None:
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=total, initial=initial, unit=unit, dynamic_ncols=True)
            except ModuleNotFoundError:
                pass

    def eta_s(self) -> float | None:
        """Seconds left at the rate so far (None before the first item)."""
        done = self.n - self._initial
        if done <= 0:
            return None
        return (time.monotonic() - self._start) / done * max(0, self.total - self.n)

    def line(self, text: str = "") -> str:
        pct = 100 * self.n // max(1, self.total)
        eta = self.eta_s()
        timing = f"{duration(time.monotonic() - self._start)} elapsed" + (
            f", ETA {duration(eta)}" if eta is not None else ""
        )
        return f"{self.n}/{self.total} {self.unit} ({pct}%) {text} | {timing}".replace("  |", " |")

    def update(self, k: int = 1, text: str = "") -> None:
        self.n += k
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(k)
            if text:
                self._bar.set_postfix_str(text, refresh=False)
            return
        pct = 100 * self.n // max(1, self.total)
        due = self.n % self.every == 0 if self.every else pct // 5 != self._last_pct // 5
        if due or self.n >= self.total:
            self._last_pct = pct
            print(self.line(text), file=self.stream or sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
