"""Progress of long runs (Monte Carlo, parameter sweeps, arm simulations).

On a terminal the report is one bar redrawn in place; in a log (a file or a pipe) it is plain
lines, one per tenth of the work, so a log stays readable. ``progress=False`` everywhere means
silence; ``progress=True`` reports on stderr.
"""
from __future__ import annotations

import sys
import time
from typing import Any, TextIO


class Progress:
    """``Progress(total, label)``; call ``advance(k)`` as work is done and ``close()`` at the end
    (or use it as a context manager)."""

    def __init__(self, total: float, label: str, *, stream: TextIO | None = None, unit: str = "", width: int = 30):
        self.total = float(total)
        self.label, self.unit, self.width = label, unit, width
        self.stream = sys.stderr if stream is None else stream
        self.done = 0.0
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._next_line = 0.1
        self._t0 = time.perf_counter()

    def _fmt(self, value: float) -> str:
        return f"{value:g}{self.unit}"

    def update(self, done: float) -> None:
        """Report that ``done`` (of ``total``) is finished."""
        self.done = min(float(done), self.total)
        frac = self.done / self.total if self.total > 0 else 1.0
        elapsed = time.perf_counter() - self._t0
        if self._tty:
            n = int(round(frac * self.width))
            self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (self.width - n)}] "
                              f"{self._fmt(self.done)}/{self._fmt(self.total)} {elapsed:6.1f} s")
            self.stream.flush()
        elif frac >= self._next_line - 1e-12 or frac >= 1.0:
            self.stream.write(f"{self.label}: {self._fmt(self.done)}/{self._fmt(self.total)} "
                              f"({100 * frac:.0f} %) after {elapsed:.1f} s\n")
            self.stream.flush()
            while self._next_line <= frac + 1e-12:
                self._next_line += 0.1

    def advance(self, k: float = 1.0) -> None:
        self.update(self.done + k)

    def close(self) -> None:
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def progress_or_none(enabled: bool, total: float, label: str, **kw: Any) -> Progress | None:
    """A ``Progress`` when ``enabled``, else None (callers test ``if bar: bar.advance()``)."""
    return Progress(total, label, **kw) if enabled else None
