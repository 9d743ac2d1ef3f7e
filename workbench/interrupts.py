"""Ctrl-C and SIGTERM that stop a run promptly and are never lost.

Python turns SIGINT into a :class:`KeyboardInterrupt` raised wherever the
interpreter happens to be. When that is a Python callback run by VTK (a
``vtkPythonAlgorithm``'s ``ProcessRequest``, an observer), VTK catches the
exception, logs it and carries on: the run completes and replaces its output.
SIGTERM, by default, ends the process at once, without the clean-up that
removes temporary files.

:func:`stop_on_signals` handles both the same way: the first signal is
*remembered* and raised as :class:`Interrupted`; loops call :func:`check` (or
iterate through :func:`checked`) so a signal swallowed by a callback is
raised again at the next step, and :mod:`workbench.atomic` checks before it
renames a finished temporary file over a target, so an interrupted run never
replaces an existing output.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterable, Iterator
from typing import TypeVar

__all__ = ["Interrupted", "check", "checked", "received", "stop_on_signals"]

T = TypeVar("T")

#: The signals :func:`stop_on_signals` handles by default.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_received: int | None = None


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal.

    A :class:`KeyboardInterrupt`, so code that cleans up on Ctrl-C cleans up
    on SIGTERM too.

    Attributes
    ----------
    signum
        The signal number (2 for SIGINT, 15 for SIGTERM).
    exit_code
        The shell's convention, ``128 + signum`` (130, 143).
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


def received() -> int | None:
    """The signal received since :func:`stop_on_signals` was entered, or ``None``."""
    return _received


def check() -> None:
    """Raise :class:`Interrupted` if a stop signal has been received (even if swallowed)."""
    if _received is not None:
        raise Interrupted(_received)


def checked(items: Iterable[T]) -> Iterator[T]:
    """``items`` one by one, raising :class:`Interrupted` before the next once a signal came."""
    for item in items:
        check()
        yield item
    check()


def _handler(signum: int, frame: object) -> None:
    global _received
    if _received is not None:
        return  # already stopping: let the clean-up run to its end
    _received = signum
    raise Interrupted(signum)


@contextlib.contextmanager
def stop_on_signals(signals: Iterable[int] = STOP_SIGNALS) -> Iterator[None]:
    """Within the block, the first of ``signals`` raises :class:`Interrupted` and is remembered.

    Later signals of the same run are only recorded, so the clean-up started
    by the first one is not cut short. Outside the main thread (where Python
    cannot install handlers) the block runs unchanged. The previous handlers
    come back on exit.
    """
    global _received
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received = None
    previous = {s: signal.signal(s, _handler) for s in signals}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
