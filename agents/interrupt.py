"""Ctrl-C and SIGTERM as a request to stop between two steps of a training loop.

A ``KeyboardInterrupt`` is raised wherever the signal lands: in the middle of a checkpoint
being written, or inside a lock of another thread's machinery (TensorBoard's event writer,
Ray's client); SIGTERM (a cluster's scheduler, ``kill``) ends the process with nothing saved.
Stopping between steps leaves the run in a known state instead. Inside
``with StopRequest() as stop:`` the first signal only sets ``stop.requested`` (and
``stop.signum``), which the loop checks between steps; it also puts the previous handlers
back, so a second one interrupts at once, as usual, except inside ``with deferred_signals():``
(a save under way), where it waits until the save is complete. Outside the main thread, where
signals never arrive, and where a signal is ignored (a job started in the background by a
non-interactive shell ignores SIGINT), nothing changes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType, TracebackType
from typing import Any

__all__ = ["EXIT_CODES", "StopRequest", "deferred_signals"]

# What a shell reports for a process ended by the signal: 128 + its number.
EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class StopRequest:
    """``requested`` turns True at the first of ``signals`` inside the ``with`` block;
    ``signum`` says which one it was.

    Example:
        >>> with StopRequest((signal.SIGINT, signal.SIGTERM)) as stop:
        ...     stop.requested
        False
    """

    def __init__(self, signals: tuple[int, ...] = (signal.SIGINT,)) -> None:
        self.signals = signals
        self.requested = False
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopRequest:
        if _main_thread():
            for signum in self.signals:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._request)
        return self

    def _request(self, signum: int, frame: FrameType | None) -> None:
        self.requested = True
        self.signum = signum
        self._restore()

    def _restore(self) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._restore()


@contextlib.contextmanager
def deferred_signals(signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done, then reach the handlers that were in
    place (a :class:`StopRequest`'s, or Python's default: KeyboardInterrupt, termination).

    So that a second Ctrl-C, or a scheduler's SIGTERM after a first one, cannot cut a save in
    half. In threads other than the main one it does nothing (signals only reach the main one).
    """
    if not _main_thread():
        yield
        return
    pending: list[int] = []
    previous = {}
    for signum in signals:
        handler = signal.getsignal(signum)
        if handler is not signal.SIG_IGN:
            previous[signum] = signal.signal(signum, lambda s, f: pending.append(s))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(pending):  # each signal once, in order
            os.kill(os.getpid(), signum)
