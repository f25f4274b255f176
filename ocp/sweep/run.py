"""A sweep from its plan to its folder: submit the variants, record each row, write the table.

The sweep folder ``DIR`` grows as variants finish, so unlike a solve it is not swapped in
whole; it follows the run-folder rules (:mod:`ocp.runfolder`) where they apply:

- one sweep at a time: the lock ``.DIR.lock`` beside it (a second sweep is refused with
  :class:`ocp.runfolder.BusyError`, which names the first);
- every finished variant is appended to ``journal.jsonl`` at once, so a killed sweep keeps its
  finished rows, and a rerun into the same folder skips every variant whose key is there
  (but for an ``error`` row: a lost worker or a bug, which is run again);
- the table, the envelope and the figures are written atomically, and ``sweep.json`` (the
  head record: the plan, the counts, the timings) lists every file of the folder with its
  SHA-256 (``ocp.runfolder.verify(DIR, "sweep.json")`` checks it).
"""
from __future__ import annotations

import contextlib
import datetime
import os
import threading
import time
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .. import runfolder
from ..spec import Spec
from . import table as tbl
from .engines import executor, run_variant
from .figures import write_figures
from .plan import Variant, base_dir_of, structure_hash
from .progress import Progress
from .reuse import scales_of

HEAD = "sweep.json"
_ENVELOPE_EVERY = 5.0  # s between envelope writes while the sweep runs


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did: its folder, every row of its plan (plan order) and the counts."""

    folder: Path
    rows: list
    run: int
    skipped: int
    solved: int
    failed: int
    engine: str
    elapsed: float


@contextlib.contextmanager
def _locked(out: Path, command: str):
    """Hold the run-folder lock of ``out`` (see :class:`ocp.runfolder.Run`)."""
    if out.exists() and not out.is_dir():
        raise runfolder.RunFolderError(f"output folder {str(out)!r}: expected a folder, it is an existing file")
    if out.is_dir() and any(out.iterdir()) and not ((out / tbl.JOURNAL).is_file() or (out / HEAD).is_file()):
        raise runfolder.RunFolderError(f"output folder {str(out)!r} holds files that are not a sweep "
                                       f"(no {tbl.JOURNAL} or {HEAD}); choose a new or empty folder")
    with runfolder.Run(out, command=command).locked():  # a sweep folder grows in place
        out.mkdir(parents=True, exist_ok=True)
        yield


def _import_matplotlib() -> None:
    with contextlib.suppress(Exception):  # the figures import it again and report their own errors
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401


def _row(v: Variant, result: dict) -> dict:
    return {"index": v.index, **v.params, "spec_hash": v.spec_hash, **result, "key": v.key}


def sweep(spec: Spec, variants: list[Variant], out, method: str = "book", options: dict | None = None,
          workers: int | None = None, scheduler: str | None = None, dask_local: bool = False,
          keep_nominals: bool = False, report: Callable[[str], None] | None = None,
          command: str = "ocp sweep", definition: dict | None = None) -> SweepResult:
    """Run every variant not yet in ``out`` and write the sweep's files.

    Parameters
    ----------
    spec : Spec
        The base spec (its folder resolves the variants' files).
    variants : list of Variant
        From :func:`ocp.sweep.plan.plan`, validated.
    out : path
        The sweep folder (new, empty, or an earlier sweep's: its finished variants are skipped).
    method, options
        The method and, for the collocation, its settings.
    workers, scheduler, dask_local
        The engine (:func:`ocp.sweep.engines.executor`).
    keep_nominals : bool
        Write each solved variant's full nominal into ``out/nominals/<key>/``.
    report : callable, optional
        Receives the progress lines.
    command : str
        What the lock records.
    definition : dict, optional
        The sweep's definition as given (the ``--set`` texts, the sample, the seed), recorded in
        ``sweep.json``.

    Raises
    ------
    RunFolderError, BusyError
        ``out`` unusable or in use.
    """
    out = Path(os.path.realpath(out))
    params = list(variants[0].params) if variants else []
    paths = params
    base_dir = str(base_dir_of(spec))
    tic = time.monotonic()
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    with _locked(out, command):
        done = tbl.read_journal(out)
        # an 'error' (a lost worker, a bug) says nothing of the variant: it runs again
        todo = [v for v in variants if v.key not in done or done[v.key].get("status") == "error"]
        skipped = len(variants) - len(todo)
        if skipped and report is not None:
            report(f"sweep: {skipped} of {len(variants)} variants already done in {out} (by hash), skipped")
        env = tbl.Envelope.read(out)
        progress = Progress(len(todo), report)
        # each swept leaf's span over the plan: a worker's distance between variants is in these
        scales = scales_of([[float(v.params[p]) for p in paths] for v in variants]) if variants else []
        engine = "nothing to run"
        if todo:
            # matplotlib's import (about 0.7 s) while the workers run, not after the last variant
            threading.Thread(target=_import_matplotlib, name="ocp-sweep-figures", daemon=True).start()
            with executor(workers, scheduler, dask_local) as (pool, engine):
                if report is not None:
                    report(f"sweep: {len(todo)} variants on {engine}")
                futures = {}
                for v in todo:
                    task = {"data": v.data, "base_dir": base_dir, "source": spec._source,
                            "method": method, "options": options or {}, "key": v.key,
                            "structure": structure_hash(v.data, paths), "paths": paths,
                            "values": [v.params[p] for p in paths], "scales": scales,
                            "keep": str(out / "nominals" / v.key) if keep_nominals else None}
                    futures[pool.submit(run_variant, task)] = v
                last_env = time.monotonic()
                try:
                    for fut in as_completed(futures):
                        v = futures[fut]
                        try:
                            result = fut.result()
                        except Exception as err:  # noqa: BLE001 (a worker that died: this row fails, the sweep goes on)
                            result = {"status": "error", "message": f"worker lost: {type(err).__name__}: {err}"}
                        row = _row(v, result)
                        tbl.append(out, row)
                        done[v.key] = {k: x for k, x in row.items() if k not in tbl.SERIES}
                        if row["status"] == "solved" and "tau" in result and v.key not in env.keys:
                            env.add(v.key, result["t"], result["tau"])
                        progress.finished(row["status"] == "solved")
                        if time.monotonic() - last_env > _ENVELOPE_EVERY:
                            env.write(out)
                            last_env = time.monotonic()
                finally:  # an interrupted sweep keeps the envelope of what it finished
                    env.write(out)
        rows = [{**done[v.key], "index": v.index, **v.params} for v in variants]
        written = tbl.write_table(out, rows, params)
        env.write(out)
        written += write_figures(out, rows, params, env)
        solved = sum(r["status"] == "solved" for r in rows)
        record = {
            "kind": "sweep", "spec": spec._source, "spec_name": spec.name, "spec_hash": spec.hash,
            "method": method, "options": options or {}, "definition": definition or {},
            "parameters": params, "variants": len(variants), "run": len(todo), "skipped": skipped,
            "solved": solved, "failed": len(rows) - solved, "engine": engine,
            "envelope_variants": len(env.keys) if not env.mixed else 0,
            "envelope_note": ("the variants have different time grids: no envelope" if env.mixed else ""),
            "started": started, "elapsed": time.monotonic() - tic,
            "files": sorted(p.name for p in written),
        }
        runfolder.write_json(out / HEAD, record)
        runfolder.seal(out, HEAD)
    return SweepResult(out, rows, len(todo), skipped, solved, len(rows) - solved, engine,
                       time.monotonic() - tic)
