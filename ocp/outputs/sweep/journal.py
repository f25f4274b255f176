"""The sweep's journal, ``journal.jsonl``: one JSON line per finished variant, on disk at once.

Written append-only: the file is opened with ``O_APPEND``, each row is one ``write`` of one
whole line, then ``fsync``, so a killed sweep loses at most the row it was writing, and what
it leaves is a torn last line, never a torn row in the middle.  Before the first append a
sweep ends a torn last line with a newline, so the next row starts a line of its own instead of
being glued to the torn one.

Read line by line, nothing trusted blindly: a line that is not UTF-8, not JSON, or not a row
(an object with a ``key`` and a ``status``, both text) is skipped with a warning naming its
line number, and its variant, not being in the journal, runs again.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Callable

JOURNAL = "journal.jsonl"
SERIES = ("t", "tau")  # in a worker's row, not in the journal or the table
REQUIRED = ("key", "status")


def _why_not_a_row(raw: bytes):
    """(row, None) for a good line, (None, why) for a bad one."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        return None, f"not UTF-8 (byte {err.start})"
    try:
        row = json.loads(text)
    except json.JSONDecodeError as err:
        return None, f"not JSON ({err.msg} at column {err.colno})"
    if not isinstance(row, dict):
        return None, f"expected a JSON object, got {type(row).__name__}"
    missing = [k for k in REQUIRED if not isinstance(row.get(k), str)]
    if missing:
        return None, f"no {' or '.join(missing)} (text)"
    return row, None


def read_journal(folder, warn: Callable[[str], None] | None = None) -> dict[str, dict]:
    """The rows already finished in ``folder``, by key (a later row of a key wins).

    Parameters
    ----------
    folder : path
        The sweep folder.
    warn : callable, optional
        Receives one line per skipped line of the journal (the CLI writes it to stderr).
    """
    out: dict[str, dict] = {}
    path = Path(folder) / JOURNAL
    try:
        blob = path.read_bytes()
    except FileNotFoundError:
        return out
    lines = blob.split(b"\n")
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        row, why = _why_not_a_row(raw)
        if row is None:
            if warn is not None:
                torn = " (the last line, torn: the sweep that wrote it was killed)" if number == len(lines) else ""
                warn(f"sweep: {path} line {number} skipped, {why}{torn}; its variant runs again")
            continue
        out[row["key"]] = row
    return out


def _clean(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value


def line_of(row: dict) -> bytes:
    """One row as its journal line (no series, NaN and infinities as null), newline included."""
    record = {k: _clean(v) for k, v in row.items() if k not in SERIES}
    return (json.dumps(record, allow_nan=False) + "\n").encode("utf-8")


class Journal:
    """The journal of one sweep folder, open for appending (a context manager).

    Opening ends a torn last line (a killed sweep's) with a newline.
    """

    def __init__(self, folder):
        self.path = Path(folder) / JOURNAL
        self._fd: int | None = None

    def __enter__(self) -> "Journal":
        new = not self.path.exists()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_CLOEXEC, 0o666)
        size = os.fstat(self._fd).st_size
        if size:
            with open(self.path, "rb") as fh:
                fh.seek(size - 1)
                if fh.read(1) != b"\n":
                    self._write(b"\n")
        if new:  # the journal's name in its folder survives a crash too
            dir_fd = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(dir_fd)
            finally:
                os.close(dir_fd)
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:  # one write of the whole line in practice; the rest follows it if not
            view = view[os.write(self._fd, view):]
        os.fsync(self._fd)

    def append(self, row: dict) -> None:
        """Append one finished row as one line and flush it to disk."""
        self._write(line_of(row))


def append(folder, row: dict) -> None:
    """Append one row to the journal of ``folder`` (opened and closed for it)."""
    with Journal(folder) as journal:
        journal.append(row)
