"""Ctrl-C as a request to stop between two steps of a training loop.

A ``KeyboardInterrupt`` is raised wherever the signal lands: in the middle of a checkpoint
being written, or inside a lock of another thread's machinery (TensorBoard's event writer,
Ray's client). Stopping between steps leaves the run in a known state instead. Inside
``with StopRequest() as stop:`` the first Ctrl-C (SIGINT) only sets ``stop.requested``, which
the loop checks between steps; it also puts the previous handler back, so a second Ctrl-C
interrupts at once, as usual. Outside the main thread, where signals never arrive, and where
SIGINT is ignored (a job started in the background by a non-interactive shell), it does
nothing.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType
from typing import Any

__all__ = ["StopRequest"]


class StopRequest:
    """``requested`` turns True at the first Ctrl-C inside the ``with`` block."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def __enter__(self) -> StopRequest:
        main = threading.current_thread() is threading.main_thread()
        if main and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
            self._previous = signal.signal(signal.SIGINT, self._request)
            self._installed = True
        return self

    def _request(self, signum: int, frame: FrameType | None) -> None:
        self.requested = True
        self._restore()

    def _restore(self) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._restore()
