"""The sweep's results on disk: the journal, the table (CSV, Parquet) and the torque envelope.

- ``journal.jsonl``: one JSON line per finished variant, appended and flushed to disk as each
  one ends, so a killed sweep keeps its finished rows and a rerun skips them by key
  (:mod:`ocp.outputs.sweep.journal`);
- ``sweep.csv`` (and ``sweep.parquet`` when pyarrow is installed): a row per variant of the
  plan, in plan order, written atomically (temporary name, then rename);
- ``envelope.npz``: per torque column, its minimum and maximum over the solved variants at
  each time of the grid (``t``), and the keys it covers.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from ocp.results.runfolder import atomic_path
from ocp.outputs.sweep.journal import JOURNAL, SERIES, append, read_journal  # noqa: F401 (the journal's names, here too)

TABLE, PARQUET, ENVELOPE = "sweep.csv", "sweep.parquet", "envelope.npz"
FIXED = ("index", "key", "spec_hash", "status", "message", "iterations", "time", "cpu", "residual", "warm",
         "reused", "build", "solve", "worker")


def columns(rows: list[dict], params: list[str]) -> list[str]:
    """The table's columns: index, the swept paths, the fixed columns, the figures of merit."""
    merit = sorted({k for r in rows for k in r} - set(FIXED) - set(params) - set(SERIES))
    return ["index", *params, *FIXED[1:], *merit]


def csv_text(rows: list[dict], cols: list[str]) -> str:
    """The table as CSV: numbers exactly (``repr``), missing values empty."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else r[c])
                    for c in cols])
    return buf.getvalue()


def write_table(folder: Path, rows: list[dict], params: list[str]) -> list[Path]:
    """Write ``sweep.csv`` (and ``sweep.parquet`` with pyarrow); return the paths written."""
    cols = columns(rows, params)
    path = Path(folder) / TABLE
    with atomic_path(path) as tmp:
        tmp.write_text(csv_text(rows, cols), encoding="utf-8")
    written = [path]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    with atomic_path(Path(folder) / PARQUET) as tmp:
        pq.write_table(arrow_table(rows, cols), tmp)
    return [*written, Path(folder) / PARQUET]


def column_type(values) -> str:
    """A table column's type from its values: ``bool``, ``int``, ``float`` or ``str`` (None skipped)."""
    seen = [v for v in values if v is not None]
    if seen and all(isinstance(v, (bool, np.bool_)) for v in seen):
        return "bool"
    if seen and all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in seen):
        return "int"
    if seen and all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
                    for v in seen):
        return "float"
    return "str" if seen else "float"


def arrow_table(rows: list[dict], cols: list[str]):
    """The table as a pyarrow Table: one type per column (:func:`column_type`).

    Numbers are float64, missing ones (a failed variant's figures, a ratio without a finite
    limit) NaN; counts (index, iterations, worker) int64, booleans bool and text string, missing
    ones null.
    """
    import pyarrow as pa

    arrays = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        kind = column_type(values)
        if kind == "float":
            arrays[c] = pa.array([math.nan if v is None else float(v) for v in values], pa.float64())
        elif kind == "int":
            arrays[c] = pa.array([None if v is None else int(v) for v in values], pa.int64())
        elif kind == "bool":
            arrays[c] = pa.array([None if v is None else bool(v) for v in values], pa.bool_())
        else:
            arrays[c] = pa.array([None if v is None else str(v) for v in values], pa.string())
    return pa.table(arrays)


def read_table(folder: Path) -> list[dict]:
    """``sweep.csv`` back as rows of strings (for tests and tools)."""
    with open(Path(folder) / TABLE, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


class Envelope:
    """Minimum and maximum of every torque column over the solved variants, per time sample."""

    def __init__(self, t=None, low=None, high=None, keys=()):
        self.t = None if t is None else np.asarray(t, float)
        self.low, self.high = dict(low or {}), dict(high or {})
        self.keys = list(keys)
        self.mixed = False  # variants on different time grids: no envelope

    @classmethod
    def read(cls, folder: Path) -> "Envelope":
        path = Path(folder) / ENVELOPE
        if not path.is_file():
            return cls()
        with np.load(path, allow_pickle=False) as z:
            names = [str(n) for n in z["names"]]
            return cls(z["t"], {n: z["low"][i] for i, n in enumerate(names)},
                       {n: z["high"][i] for i, n in enumerate(names)}, [str(k) for k in z["keys"]])

    def add(self, key: str, t, tau: dict) -> bool:
        """Take one solved variant's torques in; False when its grid differs from the others'."""
        t = np.asarray(t, float)
        if self.t is None:
            self.t = t
        elif self.t.shape != t.shape or not np.array_equal(self.t, t):
            self.mixed = True
            return False
        for name, values in tau.items():
            v = np.asarray(values, float)
            self.low[name] = np.minimum(self.low.get(name, v), v)
            self.high[name] = np.maximum(self.high.get(name, v), v)
        self.keys.append(key)
        return True

    def write(self, folder: Path) -> Path | None:
        if self.t is None or not self.low or self.mixed:
            return None
        names = sorted(self.low)
        path = Path(folder) / ENVELOPE
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, t=self.t, names=np.array(names), keys=np.array(self.keys),
                         low=np.array([self.low[n] for n in names]),
                         high=np.array([self.high[n] for n in names]))
        return path
