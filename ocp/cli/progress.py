"""How the command line shows the stages of :mod:`ocp.core.progress`: one updating line on a terminal,
a log line per stage with ``--verbose``, nothing with ``--quiet`` or when stderr is not a terminal.

The updating line (``\\r`` + clear to the end of the line) names the open stages from the
outermost in, the elapsed time of the command, and, for a stage that knows its total (mesh
rounds, arms, figures), how many are done and an estimate of the time left; a background
thread redraws it a few times a second so that a long compile still shows its clock.  The
style is the sweep's (:mod:`ocp.outputs.sweep.progress`), whose lines go through :meth:`Line.show`.
"""
from __future__ import annotations

import os
import shutil
import sys
import threading
import time
from contextlib import contextmanager

from ocp.core import progress

#: Seconds between redraws of the updating line.
TICK = 0.2
#: For tests only: "tty" forces the updating line on a stderr that is not a terminal.
FORCE_ENV = "OCP_PROGRESS"


def _clock(seconds: float) -> str:
    return f"{seconds:.1f} s" if seconds < 60 else f"{int(seconds // 60)} min {seconds % 60:02.0f} s"


def _label(st) -> str:
    count = f" {st.done}/{'≤' if st.bound else ''}{st.total}" if st.total else ""
    return f"{st.name}{count}{f' ({st.note})' if st.note else ''}"


def _left(stack) -> str:
    """An estimate of the time left, from the innermost stage that knows its total."""
    for st in reversed(stack):
        if st.total and 0 < st.done < st.total:
            spent = time.monotonic() - st.start
            return f", {'≤' if st.bound else '~'}{_clock(spent / st.done * (st.total - st.done))} left"
    return ""


class Line:
    """The updating line on ``stream`` (a terminal): the open stages and the time."""

    def __init__(self, command: str, stream=None):
        self.command, self.stream = command, stream or sys.stderr
        self.stack: list = []
        self.text = ""  # a fixed status (the sweep's counts), shown after the stages
        self.t0 = time.monotonic()
        self.shown = False
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, name="ocp-progress", daemon=True)

    def __enter__(self) -> "Line":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self.clear()

    def _tick(self) -> None:
        while not self._stop.wait(TICK):
            self.draw()

    def draw(self) -> None:
        with self._lock:
            parts = " › ".join(_label(st) for st in self.stack)
            body = "; ".join(p for p in (parts, self.text) if p)
            if not body:
                return
            line = f"ocp {self.command}: {body}  [{_clock(time.monotonic() - self.t0)}{_left(self.stack)}]"
            width = shutil.get_terminal_size((100, 24)).columns - 1
            self._write("\r\x1b[K" + (line if len(line) <= width else line[:width - 1] + "…"))
            self.shown = True

    def clear(self) -> None:
        """Take the line off the terminal (before other output, and at the end)."""
        with self._lock:
            if self.shown:
                self._write("\r\x1b[K")
                self.shown = False

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed terminal: progress is not worth an error
            self._stop.set()

    def show(self, text: str) -> None:
        """A status of the command itself (e.g. the sweep's counts), kept until replaced."""
        self.text = text
        self.draw()

    def started(self, st) -> None:
        with self._lock:
            self.stack.append(st)
        self.draw()

    def advanced(self, st) -> None:
        self.draw()

    def finished(self, st, failed: bool) -> None:
        with self._lock:
            if st in self.stack:
                self.stack.remove(st)
        self.draw()


class Log:
    """``--verbose``: a line on ``stream`` per finished stage, with its duration and the clock."""

    def __init__(self, command: str, stream=None):
        self.command, self.stream = command, stream or sys.stderr
        self.stack: list = []
        self._done: dict[int, int] = {}
        self.t0 = time.monotonic()

    def __enter__(self) -> "Log":
        return self

    def __exit__(self, *exc) -> None:
        pass

    def _line(self, text: str) -> None:
        print(f"ocp {self.command}: [{_clock(time.monotonic() - self.t0)}] {text}", file=self.stream, flush=True)

    def show(self, text: str) -> None:
        self._line(text)

    def started(self, st) -> None:
        self.stack.append(st)
        self._done[id(st)] = 0

    def advanced(self, st) -> None:
        if st.total and self._done.get(id(st)) != st.done:  # a unit done, not a new note
            self._done[id(st)] = st.done
            self._line(f"{' › '.join(s.name for s in self.stack)} {st.done}/{'≤' if st.bound else ''}{st.total}"
                       f"{f' ({st.note})' if st.note else ''}")

    def finished(self, st, failed: bool) -> None:
        path = " › ".join(s.name for s in self.stack)
        if st in self.stack:
            self.stack.remove(st)
        self._done.pop(id(st), None)
        self._line(f"{path} {'failed' if failed else 'done'} in {time.monotonic() - st.start:.2f} s")


class _Silent:
    """``--quiet``, or a stderr that is no terminal: nothing shown."""

    def __enter__(self) -> "_Silent":
        return self

    def __exit__(self, *exc) -> None:
        pass

    def show(self, text: str) -> None:
        pass

    def clear(self) -> None:
        pass


class _ClearingStdout:
    """stdout that first takes the updating line off a shared terminal, so that lines don't mix."""

    def __init__(self, stream, line: Line):
        self._stream, self._line = stream, line

    def write(self, text: str) -> int:
        self._line.clear()
        return self._stream.write(text)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def reporter(args):
    """The reporter ``args`` asks for: :class:`Log` with ``--verbose``, nothing with ``--quiet``
    or off a terminal, else :class:`Line`."""
    if getattr(args, "quiet", False):
        return _Silent()
    if getattr(args, "log_stages", False) or getattr(args, "verbose", False):
        return Log(args.command)
    tty = os.environ.get(FORCE_ENV) == "tty"
    try:
        tty = tty or sys.stderr.isatty()
    except (AttributeError, ValueError):
        pass
    return Line(args.command) if tty else _Silent()


@contextmanager
def reporting(args):
    """Show the stages of the command ``args`` runs (see :func:`reporter`); yields the reporter."""
    rep = reporter(args)
    if isinstance(rep, _Silent) or args.command == "sweep":  # a sweep's workers report by its counts
        with rep, progress.listening(None):
            yield rep
        return
    saved = sys.stdout
    if isinstance(rep, Line):
        sys.stdout = _ClearingStdout(saved, rep)
    try:
        with rep, progress.listening(rep):
            yield rep
    finally:
        sys.stdout = saved
