"""The CLI's signal handling: Ctrl-C and SIGTERM end a command alike, and no interrupt is lost.

:func:`interruptible` is what ``orchestrate`` runs each command in (:mod:`orchestrator.cli`).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["Terminated", "interruptible"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as Ctrl-C raises KeyboardInterrupt, so that every cleanup runs alike."""


_RECEIVED: list[int] = []
"""The interrupts the running command received: one that library code swallowed still ends it as interrupted."""
_LOST: list[KeyboardInterrupt] = []
"""An interrupt that landed in a finaliser (``__del__``), where Python prints it and goes on, until it is raised again."""
_AGAIN = 0.05  # [s] after the finaliser, the lost interrupt is raised again (from SIGALRM) where the command runs


def _interrupt(signum: int, frame: object) -> None:
    _RECEIVED.append(signum)
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def _lost(unraisable: Any) -> None:
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _LOST.append(unraisable.exc_value)
        signal.setitimer(signal.ITIMER_REAL, _AGAIN)
    else:
        sys.__unraisablehook__(unraisable)


def _raise_lost(signum: int, frame: object) -> None:
    if _LOST:
        raise _LOST.pop()


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Within: Ctrl-C raises KeyboardInterrupt and SIGTERM :class:`Terminated`, and no interrupt is lost: one that
    landed in a finaliser is raised again, one that library code swallowed is raised when the command ends.

    The main thread only (elsewhere signals cannot be set); an ignored SIGINT (a shell's background job) stays
    ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    watched = [signal.SIGTERM] + ([signal.SIGINT] if signal.getsignal(signal.SIGINT) is signal.default_int_handler
                                  else [])
    previous = {signum: signal.signal(signum, _interrupt) for signum in watched}
    previous[signal.SIGALRM] = signal.signal(signal.SIGALRM, _raise_lost)
    hook, sys.unraisablehook = sys.unraisablehook, _lost
    _RECEIVED.clear()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        sys.unraisablehook = hook
        _LOST.clear()
        received, _RECEIVED[:] = list(_RECEIVED), []
    if received:  # the command ended although it was interrupted: what it did is done, but it was asked to stop
        raise Terminated if signal.SIGTERM in received else KeyboardInterrupt
