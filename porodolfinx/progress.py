"""A rate-limited progress line for long runs (printed on rank 0 only)."""

from __future__ import annotations

import sys
import time


class ProgressLine:
    """Prints ``label: t = ... / t_end (pct), <extra>, elapsed, left`` at most every ``every`` s."""

    def __init__(self, label: str, t_end: float, every: float = 2.0, enabled: bool = True, stream=None):
        self.label = label
        self.t_end = t_end
        self.every = every
        self.enabled = enabled
        self.stream = stream or sys.stdout
        self.start = time.perf_counter()
        self._last = self.start  # first line after `every` seconds, when the rate means something

    def update(self, t: float, extra: str = "", force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self._last < self.every):
            return
        self._last = now
        elapsed = now - self.start
        frac = min(max(t / self.t_end, 0.0), 1.0) if self.t_end > 0 else 1.0
        left = elapsed * (1.0 - frac) / frac if frac > 0 else float("nan")
        extra = f", {extra}" if extra else ""
        print(f"{self.label}: t = {t:.4g} / {self.t_end:.4g} ({100 * frac:.0f}%){extra}, "
              f"elapsed {elapsed:.1f} s, left {left:.1f} s", file=self.stream, flush=True)
