"""Progress of a training run as plain lines, for output that is not a terminal.

A progress bar redraws one line with carriage returns; written to a file (a batch job's log)
it shows nothing, or one unreadable line. :class:`ProgressLines` prints a full line instead,
at most every ``every_s`` seconds: steps done, steps per second, the last evaluation and the
time left at that rate.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["DEFAULT_EVERY_S", "ProgressLines", "format_duration", "progress_mode"]

DEFAULT_EVERY_S = 30.0


def progress_mode(enabled: bool, stream: TextIO | None = None) -> str:
    """``"bar"`` on a terminal, ``"lines"`` elsewhere, ``"off"`` when not ``enabled``."""
    if not enabled:
        return "off"
    stream = sys.stdout if stream is None else stream
    return "bar" if stream.isatty() else "lines"


def format_duration(seconds: float) -> str:
    """``42 s``, ``3 min 5 s``, ``2 h 7 min``."""
    seconds = max(int(round(seconds)), 0)
    if seconds < 60:
        return f"{seconds} s"
    minutes, sec = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {sec} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes} min"


class ProgressLines:
    """Prints ``progress: 12288/200000 steps (6 %), 410 steps/s, last evaluation 31.2, about
    7 min 38 s left`` when :meth:`update` is called and ``every_s`` seconds have passed since
    the last line (``0``: at every call).

    Example:
        >>> import io
        >>> out = io.StringIO()
        >>> lines = ProgressLines(total=1000, start=0, every_s=0, stream=out)
        >>> lines.update(250, last_eval=None)
        >>> out.getvalue().startswith("progress: 250/1000 steps (25 %), ")
        True
    """

    def __init__(
        self, total: int, start: int, every_s: float = DEFAULT_EVERY_S, stream: TextIO | None = None
    ) -> None:
        self.total, self.start, self.every_s = total, start, every_s
        self.stream = sys.stdout if stream is None else stream
        self.t0 = self.last = time.monotonic()

    def update(self, steps: int, last_eval: float | None) -> None:
        now = time.monotonic()
        if now - self.last < self.every_s:
            return
        self.last = now
        rate = (steps - self.start) / max(now - self.t0, 1e-9)
        done = min(steps, self.total)
        parts = [f"progress: {done}/{self.total} steps ({100 * done // max(self.total, 1)} %)"]
        parts.append(f"{rate:.0f} steps/s")
        evaluated = "no evaluation yet" if last_eval is None else f"last evaluation {last_eval:.1f}"
        parts.append(evaluated)
        if rate > 0 and steps < self.total:
            parts.append(f"about {format_duration((self.total - steps) / rate)} left")
        print(", ".join(parts), file=self.stream, flush=True)
