"""A progress bar: tqdm when it is installed, a plain line every few percent otherwise."""

from __future__ import annotations

import sys


class Progress:
    def __init__(self, total: int, initial: int = 0, enabled: bool = True, unit: str = "it") -> None:
        self.total, self.n, self.enabled, self.unit = total, initial, enabled, unit
        self._bar = None
        self._last_pct = -1
        if enabled:
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=total, initial=initial, unit=unit, dynamic_ncols=True)
            except ModuleNotFoundError:
                pass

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
        if pct // 5 != self._last_pct // 5:
            self._last_pct = pct
            print(f"{self.n}/{self.total} {self.unit} ({pct}%) {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
