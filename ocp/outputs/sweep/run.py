"""A sweep from its plan to its folder: submit the variants, record each row, write the table.

The sweep folder ``DIR`` grows as variants finish, so unlike a solve it is not swapped in
whole; it follows the run-folder rules (:mod:`ocp.results.runfolder`) where they apply:

- one sweep at a time: the lock ``.DIR.lock`` beside it (a second sweep is refused with
  :class:`ocp.results.runfolder.BusyError`, which names the first);
- the plan is walked lazily: each variant is built and validated when its turn comes, and at
  most a few variants per worker are in flight, so the memory of a sweep does not grow with
  its plan but for one row per variant;
- every finished variant is appended to ``journal.jsonl`` at once (:mod:`ocp.outputs.sweep.journal`),
  so a killed sweep keeps its finished rows, and a rerun into the same folder skips every
  variant whose key is there (but for an ``error`` row: a lost worker or a bug, which is run
  again);
- the table, the envelope and the figures are written atomically, and ``sweep.json`` (the
  head record: the plan, the counts, the timings) lists every final file of the folder with its
  size and SHA-256 (``ocp.results.runfolder.verify(DIR, "sweep.json")`` checks it); the temporary
  files a killed sweep left are removed first and never listed.
"""
from __future__ import annotations

import contextlib
import datetime
import fcntl
import os
import shutil
import threading
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ocp.results import runfolder
from ocp.core.interrupts import check_interrupted
from ocp.outputs.sweep import table as tbl
from ocp.outputs.sweep.engines import default_workers, executor, run_variant
from ocp.outputs.sweep.figures import torque_units, write_figures
from ocp.outputs.sweep.journal import Journal, read_journal
from ocp.outputs.sweep.limits import check_scheduler, check_workers, worker_count
from ocp.outputs.sweep.progress import Progress
from ocp.spec.variants import Base, Variant, structure_hash

HEAD = "sweep.json"
_ENVELOPE_EVERY = 5.0  # s between envelope writes while the sweep runs
_IN_FLIGHT_PER_WORKER = 2  # variants submitted ahead per worker: one running, one waiting
_IN_FLIGHT_SCHEDULER = 1024  # a scheduler's workers come and go: a fixed bound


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
    """Hold the run-folder lock of ``out`` (see :class:`ocp.results.runfolder.Run`)."""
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


def final_files(folder: Path, head: str = HEAD) -> list[Path]:
    """The files of a sweep folder its manifest lists: all but the head, the temporary files
    of :func:`ocp.results.runfolder.atomic_path` (:data:`ocp.results.runfolder.TEMPORARY`, anywhere) and empty files
    (a write a kill cut short: no final file of a sweep is empty)."""
    out = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if (p.is_file() and rel.as_posix() != head and not any(runfolder.TEMPORARY.match(part) for part in rel.parts)
                and p.stat().st_size > 0):
            out.append(p)
    return out


def _remove_leftovers(folder: Path) -> None:
    """Remove the temporary files and kept-nominal run folders killed sweeps left (the sweep's
    lock is held and no worker runs yet: no live writer owns them)."""
    for p in folder.rglob(".*.tmp"):
        if p.is_file() and runfolder.TEMPORARY.match(p.name):  # ocp.results.runfolder.atomic_path's names
            with contextlib.suppress(OSError):
                p.unlink()
    nominals = folder / "nominals"
    if nominals.is_dir():
        for p in nominals.iterdir():
            if runfolder.PRIVATE.match(p.name) and p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
        with contextlib.suppress(OSError):
            nominals.rmdir()  # emptied: no folder the manifest cannot list


def _remove_nominal_locks(folder: Path) -> None:
    """Remove the locks the kept nominals were written under (``nominals/.<key>.lock``), each
    only when it can be taken at once: no other run holds it."""
    nominals = folder / "nominals"
    if not nominals.is_dir():
        return
    for p in nominals.glob(".*.lock"):
        with contextlib.suppress(OSError):
            fd = os.open(p, os.O_RDWR | os.O_CLOEXEC | os.O_NOFOLLOW)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                os.unlink(p)
            finally:
                os.close(fd)


def _seal(folder: Path, record: dict) -> None:
    """Write ``sweep.json``: the record, the tool and folder format, the manifest of the final files."""
    manifest = {p.relative_to(folder).as_posix(): runfolder.digest(p) for p in final_files(folder)}
    runfolder.write_json(folder / HEAD, {**record, "tool": runfolder.TOOL, "format": runfolder.FORMAT,
                                         "manifest": manifest})


def _previous(out: Path, warn) -> None:
    """Check what an earlier sweep left: its ``sweep.json``, read through the folder reader
    (:func:`ocp.results.runfolder.read_verified`: names, sizes and hashes; the journal may have grown)."""
    if not os.path.lexists(out / HEAD):
        return
    try:
        record = runfolder.read_verified(out, HEAD, exact=False).record
    except runfolder.ManifestError as err:  # a sweep killed while it ran: the journal is what counts
        if warn is not None:
            warn(f"sweep: the folder changed after its {HEAD} was written (a sweep interrupted or killed "
                 f"since?): {err}; the journal's rows are read one by one and the table is written anew")
        return
    if record.get("kind") != "sweep":
        raise runfolder.RunFolderError(f"output folder {str(out)!r}: its {HEAD} is not a sweep's "
                                       f"(kind {record.get('kind')!r}); choose a new or empty folder")


def _envelope(out: Path, warn) -> tbl.Envelope:
    try:
        return tbl.Envelope.read(out)
    except Exception as err:  # noqa: BLE001 (a torn or foreign file: start a new envelope)
        if warn is not None:
            warn(f"sweep: {out / tbl.ENVELOPE} unreadable ({type(err).__name__}: {err}); the envelope "
                 "starts anew and covers the variants run from now on")
        return tbl.Envelope()


def sweep(variants, out, method: str = "book", options: dict | None = None,
          workers: int | None = None, scheduler: str | None = None, dask_local: bool = False,
          keep_nominals: bool = False, report: Callable[[str], None] | None = None,
          command: str = "ocp sweep", definition: dict | None = None, system=None) -> SweepResult:
    """Run every variant not yet in ``out`` and write the sweep's files.

    Parameters
    ----------
    variants : ocp.cli.plan.Plan
        From :func:`ocp.cli.plan.plan` (a sequence of :class:`~ocp.spec.variants.Variant`,
        made one at a time): its :class:`~ocp.spec.variants.Base` names the base spec in the
        record and its folder resolves the variants' files.
    out : path
        The sweep folder (new, empty, or an earlier sweep's: its finished variants are skipped).
    method, options
        The method and, for the collocation, its settings.
    workers, scheduler, dask_local
        The engine (:func:`ocp.outputs.sweep.engines.executor`); ``workers`` is capped at the cores this
        process may use and at the number of variants (the engine line says so).
    keep_nominals : bool
        Write each solved variant's full nominal into ``out/nominals/<key>/``.
    report : callable, optional
        Receives the progress lines and the warnings (a skipped journal line).
    command : str
        What the lock records.
    definition : dict, optional
        The sweep's definition as given (the ``--set`` texts, the sample, the seed), recorded in
        ``sweep.json``.
    system : System, optional
        The base spec's (:func:`ocp.pipeline.system_of`): its arms give the torque columns'
        units on the figures (N or N·m per joint), as the plan gives the swept leaves'.

    Raises
    ------
    SpecError
        ``workers`` or ``scheduler`` not usable (before ``out`` is touched).
    RunFolderError, BusyError
        ``out`` unusable or in use.
    """
    check_workers(workers)
    check_scheduler(scheduler)
    out = Path(os.path.realpath(out))
    paths = list(variants.paths) if hasattr(variants, "paths") else list(variants[0].params) if len(variants) else []
    total = len(variants)
    n, capped = (workers or 0, "") if scheduler else worker_count(workers, total, default_workers())
    window = _IN_FLIGHT_SCHEDULER if scheduler else _IN_FLIGHT_PER_WORKER * n
    base: Base = variants.base
    units = {**(variants.units() if hasattr(variants, "units") else {}),
             **(torque_units(system) if system is not None else {})}
    tic = time.monotonic()
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    with _locked(out, command):
        _remove_leftovers(out)
        _previous(out, report)
        done = read_journal(out, warn=report)
        env = _envelope(out, report)
        # each swept leaf's span over the plan: a worker's distance between variants is in these
        scales = variants.scales() if hasattr(variants, "scales") else [1.0] * len(paths)
        order: list[tuple[str, dict]] = []  # per plan index: the key and the swept values
        progress = Progress(total, report)
        state = {"engine": "nothing to run", "last_env": time.monotonic()}
        skipped = 0
        with Journal(out) as journal, contextlib.ExitStack() as stack:
            inflight: dict = {}

            def record(v: Variant, result: dict) -> None:
                row = _row(v, result)
                journal.append(row)
                done[v.key] = {k: x for k, x in row.items() if k not in tbl.SERIES}
                if row["status"] == "solved" and "tau" in result and v.key not in env.keys:
                    env.add(v.key, result["t"], result["tau"])
                progress.finished(row["status"] == "solved")
                if time.monotonic() - state["last_env"] > _ENVELOPE_EVERY:
                    env.write(out)
                    state["last_env"] = time.monotonic()

            def collect(block: bool) -> None:
                finished, _ = wait(list(inflight), timeout=None if block else 0, return_when=FIRST_COMPLETED)
                for fut in finished:
                    v = inflight.pop(fut)
                    try:
                        result = fut.result()
                    except Exception as err:  # noqa: BLE001 (a worker that died: this row fails, the sweep goes on)
                        result = {"status": "error", "message": f"worker lost: {type(err).__name__}: {err}"}
                    record(v, result)
                check_interrupted()

            try:
                for v in variants:  # built and validated one at a time (checks for a signal)
                    order.append((v.key, v.params))
                    if v.key in done and done[v.key].get("status") != "error":
                        skipped += 1  # an 'error' (a lost worker, a bug) says nothing: it runs again
                        progress.total -= 1
                        continue
                    if v.error:
                        record(v, {"status": "invalid", "message": v.error})
                        continue
                    if state["engine"] == "nothing to run":
                        # matplotlib's import (a noticeable wait) while the workers run, not after the last variant
                        threading.Thread(target=_import_matplotlib, name="ocp-sweep-figures", daemon=True).start()
                        pool, state["engine"] = stack.enter_context(executor(n or None, scheduler, dask_local))
                        if report is not None:
                            report(f"sweep: running on {state['engine']}" + (f" ({capped})" if capped else ""))
                    while len(inflight) >= window:
                        collect(block=True)
                    inflight[pool.submit(run_variant, _task(v, base, method, options, paths,
                                                            scales, out, keep_nominals))] = v
                    if inflight:
                        collect(block=False)
                if skipped and report is not None:
                    report(f"sweep: {skipped} of {total} variants already done in {out} (by hash), skipped")
                while inflight:
                    collect(block=True)
            finally:  # an interrupted sweep keeps the envelope of what it finished
                env.write(out)
        _remove_nominal_locks(out)
        rows = [{**done[key], "index": i, **params} for i, (key, params) in enumerate(order)]
        written = tbl.write_table(out, rows, paths)
        env.write(out)
        written += write_figures(out, rows, paths, env, units=units)
        solved = sum(r["status"] == "solved" for r in rows)
        record_ = {
            "kind": "sweep", "spec": base.source, "spec_name": base.name, "spec_hash": base.hash,
            "method": method, "options": options or {}, "definition": definition or {},
            "parameters": paths, "variants": total, "run": total - skipped, "skipped": skipped,
            "solved": solved, "failed": len(rows) - solved, "engine": state["engine"],
            "envelope_variants": len(env.keys) if not env.mixed else 0,
            "envelope_note": ("the variants have different time grids: no envelope" if env.mixed else ""),
            "started": started, "elapsed": time.monotonic() - tic,
            "files": sorted(p.name for p in written),
        }
        _seal(out, record_)
    return SweepResult(out, rows, total - skipped, skipped, solved, len(rows) - solved, state["engine"],
                       time.monotonic() - tic)


def _task(v: Variant, base: Base, method: str, options, paths, scales, out: Path, keep: bool) -> dict:
    """What a worker receives for one variant (plain data: its spec data, not a spec)."""
    return {"data": v.data, "base_dir": str(base.folder), "source": base.source, "method": method,
            "options": options or {}, "key": v.key, "structure": structure_hash(v.data, paths),
            "paths": paths, "values": [v.params[p] for p in paths], "scales": scales,
            "keep": str(out / "nominals" / v.key) if keep else None}
