"""Progress of long work: the stages library code opens, and the one listener that hears them.

Library code never prints; where a piece of work can take a while (a book phase, compiling
a collocation NLP, a mesh round, the inverse kinematics of an arm, figures) it opens a stage::

    with progress.stage("mesh round", total=rounds) as st:
        ...
        st.advance()          # one more of ``total`` done (an estimate of the time left)

    for arm in progress.steps("joints", arms, label=lambda a: a.name):
        ...                   # the same, on a loop

Nothing listens by default, and then :func:`stage` returns one shared object that does
nothing, so the calls cost next to nothing in library use, tests and sweep workers.  The
command line installs a listener (:func:`listening`, the reporters of ``ocp.cli.progress``)
that draws the open stages on a terminal or logs them.  A listener hears only the process
that installed it: a forked worker inherits the variable, not the listener.
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Protocol

__all__ = ["Stage", "Listener", "stage", "steps", "note", "listening", "active"]


class Listener(Protocol):
    """What the command line installs: told when a stage opens, advances and closes."""

    def started(self, st: "Stage") -> None: ...

    def advanced(self, st: "Stage") -> None: ...

    def finished(self, st: "Stage", failed: bool) -> None: ...


class Stage:
    """An open stage: its name, how much of ``total`` (None: unknown) is done, and when it began."""

    __slots__ = ("name", "total", "done", "note", "start", "bound", "_listener")

    def __init__(self, name: str, total: int | None, listener, bound: bool = False):
        self.name, self.total, self.done, self.note = name, total, 0, ""
        self.bound = bound  # ``total`` is at most how many there will be (e.g. mesh rounds)
        self.start = time.monotonic()
        self._listener = listener

    def advance(self, n: int = 1, note: str = "") -> None:
        """``n`` more units of ``total`` done; ``note``: what is being done now (shown after the name)."""
        self.done += n
        if note:
            self.note = note
        self._listener.advanced(self)

    def describe(self, note: str) -> None:
        """What is being done now within the stage (e.g. ``"compiling"``), without advancing."""
        self.note = note
        self._listener.advanced(self)

    def __enter__(self) -> "Stage":
        _open.append(self)
        self._listener.started(self)
        return self

    def __exit__(self, kind, value, tb) -> None:
        if self in _open:
            _open.remove(self)
        self._listener.finished(self, kind is not None and kind is not GeneratorExit)  # a loop's break: done


class _Silent:
    """The stage handed out when nothing listens: every call does nothing."""

    __slots__ = ()
    name, total, done, note, bound = "", None, 0, "", False

    def advance(self, n: int = 1, note: str = "") -> None:
        pass

    def describe(self, note: str) -> None:
        pass

    def __enter__(self) -> "_Silent":
        return self

    def __exit__(self, kind, value, tb) -> None:
        pass


_SILENT = _Silent()
_listener: Listener | None = None
_pid = 0
_open: list[Stage] = []  # the stages entered and not yet left, outermost first


def stage(name: str, total: int | None = None, bound: bool = False) -> Stage | _Silent:
    """A context manager for one stage of work named ``name`` (``total``: units, if known;
    ``bound``: ``total`` is only the most there can be, e.g. a mesh refinement's budget).

    Cheap when nothing listens (a shared do-nothing object); use it as ``with stage(...) as st``
    and call ``st.advance()`` per unit done.
    """
    if _listener is None or _pid != os.getpid():
        return _SILENT
    return Stage(name, total, _listener, bound)


def steps(name: str, items, label=None, total: int | None = None, bound: bool = False):
    """``items`` as they are, counted as the units of a stage ``name`` (a one-line hook on a loop:
    ``for ph in steps("phases", phases, label=lambda ph: ph.name)``); ``label(item)``: the note
    shown while an item is worked on; ``total``: the count (or a bound) when ``items`` is an
    iterator not to be listed (e.g. ``itertools.count()``), ``bound``: only its upper bound.
    When nothing listens, ``items`` itself is returned."""
    if _listener is None or _pid != os.getpid():
        return items
    if total is None:
        items = list(items)
        total = len(items)
    return _counted(name, items, label, total, bound)


def note(text: str) -> None:
    """What the innermost open stage is doing now (e.g. ``"solving"`` after a compile)."""
    if _open and _listener is not None:
        _open[-1].describe(text)


def _counted(name: str, items, label, total: int, bound: bool):
    with stage(name, total=total, bound=bound) as st:
        for item in items:
            if label is not None:
                st.describe(str(label(item)))
            yield item
            st.advance()


def active() -> bool:
    """Whether a listener hears this process's stages (to skip building costly notes)."""
    return _listener is not None and _pid == os.getpid()


@contextmanager
def listening(listener: Listener | None):
    """Install ``listener`` for the stages opened inside the block (None: silence them)."""
    global _listener, _pid
    before = (_listener, _pid)
    _listener, _pid = listener, os.getpid()
    try:
        yield listener
    finally:
        _listener, _pid = before
