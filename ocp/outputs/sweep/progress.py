"""Progress of a sweep: variants done, failed and remaining, the rate and the time left."""
from __future__ import annotations

import time
from typing import Callable


class Progress:
    """Counts finished variants and says so through ``report`` (one line each time).

    Parameters
    ----------
    total : int
        Variants to run in this sweep (those skipped as already done excluded).
    report : callable, optional
        Receives each line (the CLI writes them to stderr); None: silent.
    clock : callable
        Seconds, monotonic (for tests).
    """

    def __init__(self, total: int, report: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.total, self.report, self.clock = total, report, clock
        self.done = self.failed = 0
        self.start = clock()

    @property
    def remaining(self) -> int:
        return self.total - self.done - self.failed

    def rate(self) -> float:
        """Finished variants per second so far (0 before the first)."""
        elapsed = self.clock() - self.start
        finished = self.done + self.failed
        return finished / elapsed if finished and elapsed > 0 else 0.0

    def line(self) -> str:
        rate = self.rate()
        left = f", ~{self.remaining / rate:.0f} s left" if rate > 0 and self.remaining else ""
        return (f"sweep: {self.done} done, {self.failed} failed, {self.remaining} remaining "
                f"of {self.total}; {rate:.2f} variants/s{left}")

    def finished(self, ok: bool) -> None:
        """One variant finished (``ok``: solved)."""
        if ok:
            self.done += 1
        else:
            self.failed += 1
        if self.report is not None:
            self.report(self.line())
