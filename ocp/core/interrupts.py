"""SIGINT and SIGTERM as an exception a run can act on, and held back where it must not.

Inside :func:`interrupts` both signals raise :class:`Interrupted`, which is not an
``Exception``: no ``except Exception`` of a solver adapter turns Ctrl-C into a solver failure.
Each signal is also recorded, so :func:`check_interrupted` catches one that a native library
(CasADi, IPOPT) swallowed.  :func:`held` keeps them back around a step that must not be cut
in half (a folder swap).
"""
from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Iterator

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived.

    Attributes
    ----------
    signum : int
        Which signal.
    written : pathlib.Path or None
        The run's folder if the signal came once the run was complete and swapped in.
    """

    def __init__(self, signum: int, written=None):
        self.signum = int(signum)
        self.written = written
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        """128 + the signal number (130 for SIGINT, 143 for SIGTERM), as shells report it."""
        return 128 + self.signum


_received: list[int] = []
_held: list[bool] = []


def _on_signal(signum, frame):
    _received.append(signum)
    if not _held:  # inside held() the signal is only recorded, and raised after
        raise Interrupted(signum)


@contextlib.contextmanager
def interrupts() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`Interrupted` inside the block.

    The signal is also recorded, so :func:`check_interrupted` catches one that a native
    library (CasADi, IPOPT) swallowed and turned into an ordinary failure.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # handlers can only be set from the main thread
        return
    previous = {s: signal.signal(s, _on_signal) for s in _SIGNALS}
    hook = sys.unraisablehook
    sys.unraisablehook = _quiet_interrupts(hook)
    _received.clear()
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        sys.unraisablehook = hook
        _received.clear()


def _quiet_interrupts(previous):
    """An unraisable-exception hook that drops :class:`Interrupted` (a signal that arrived inside
    a callback Python cannot raise from, such as a weakref callback of the import machinery): it
    is recorded, and :func:`check_interrupted` raises it where the run can act, with no traceback."""
    def hook(unraisable):
        if not isinstance(unraisable.exc_value, Interrupted):
            previous(unraisable)
    return hook


def check_interrupted() -> None:
    """Raise :class:`Interrupted` if a signal arrived inside :func:`interrupts`."""
    if _received:
        raise Interrupted(_received[0])


@contextlib.contextmanager
def held() -> Iterator[list[int]]:
    """Hold SIGINT/SIGTERM back inside the block; yield the list of those that arrived.

    The list is filled when the block ends; the caller decides what to do with them.  The
    signals are blocked in this thread; one delivered to another thread (a BLAS worker)
    still reaches :func:`_on_signal` in the main thread, which only records it here.
    """
    late: list[int] = []
    before = len(_received)
    _held.append(True)
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield late
    finally:
        ours = [s for s in _SIGNALS if signal.getsignal(s) is _on_signal]
        while ours and (info := signal.sigtimedwait(ours, 0)) is not None:
            _received.append(info.si_signo)
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
        _held.pop()
        late.extend(_received[before:])
