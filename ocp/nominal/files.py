"""The files of a nominal: CSV, NPZ and ``summary.json`` in a run folder, and reading them back.

A result folder holds one complete run or says it doesn't: :func:`write` and
:func:`write_failure` build the run in a private folder and swap it in whole
(:mod:`ocp.runfolder`), and ``summary.json`` lists every file with its SHA-256, which
:func:`read` checks.  Nothing is pickled.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import io
import json
import os
from pathlib import Path
from typing import Mapping

import numpy as np

from ..runfolder import ManifestError, Run, atomic_path, verify, write_json
from .meta import Meta, Phase, Status, library_versions
from .result import _META_KEY, FORMAT_VERSION, Nominal


def csv_text(t: np.ndarray, columns: Mapping[str, np.ndarray]) -> str:
    """CSV of ``t`` and ``columns`` with a header line.

    The other columns are written exactly (``%.17g`` round-trips a double).  The time column
    is rounded to 1e-12 s and written as the shortest decimal that reads back as that double
    (``0.0005``, not ``0.00050000000000000001``): times are grid points, and a reader should
    see the grid.  The exact times are in the NPZ.
    """
    t_text = [repr(float(x)) for x in np.round(np.asarray(t, dtype=float), 12)]
    lines = [",".join(["t", *columns])]
    if columns:
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack(list(columns.values())), fmt="%.17g", delimiter=",")
        lines += [f"{a},{b}" for a, b in zip(t_text, buf.getvalue().splitlines())]
    else:
        lines += t_text
    return "\n".join(lines) + "\n"


def write_csv(path: str | os.PathLike, t: np.ndarray, columns: Mapping[str, np.ndarray]) -> Path:
    """Write :func:`csv_text` to ``path`` atomically; return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(csv_text(t, columns), encoding="utf-8")
    return Path(path)


def _grid_summary(t: np.ndarray) -> dict:
    steps = np.diff(t)
    uniform = bool(np.allclose(steps, steps.mean(), rtol=1e-9, atol=0.0))
    return {"N": int(t.size), "dt": float(steps.mean()) if uniform else None,
            "dt_min": float(steps.min()), "dt_max": float(steps.max()),
            "t_start": float(t[0]), "t_end": float(t[-1])}


def write_files(nominal: Nominal, folder: str | os.PathLike) -> dict[str, Path]:
    """Write ``nominal.csv``, ``nominal.npz`` and ``summary.json`` into ``folder`` as they are.

    The building block of :func:`write` and of the CLI's runs, which write into a private
    folder and seal the manifest when the run is complete.
    Returns ``{"csv": ..., "npz": ..., "summary": ...}``.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": write_csv(out / "nominal.csv", nominal.t, nominal.columns),
             "npz": out / "nominal.npz"}
    with atomic_path(paths["npz"]) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, t=nominal.t, **nominal.columns,
                 **{_META_KEY: np.array(json.dumps(nominal.header(), allow_nan=False))})
    summary = {**nominal.meta.to_dict(), **_grid_summary(nominal.t),
               "space": nominal.space, "nodes": list(nominal.nodes),
               "contacts": list(nominal.contacts), "coords": list(nominal.coords),
               "phases": [dataclasses.asdict(p) for p in nominal.phases],
               "columns": [{"name": n, "unit": u} for n, u in nominal.units.items()],
               "files": {k: p.name for k, p in paths.items()},
               "format_version": FORMAT_VERSION}
    paths["summary"] = write_json(out / "summary.json", summary)
    return paths


def write(nominal: Nominal, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Make ``out_dir`` one complete run holding ``nominal``: CSV, NPZ and a sealed summary.

    The files are written into a private folder beside ``out_dir`` and swapped in whole
    (:class:`ocp.runfolder.Run`), so whatever was in ``out_dir`` (an earlier run, a failure)
    is replaced at once.  ``summary.json`` lists every file with its SHA-256 and size.
    Returns ``{"csv": ..., "npz": ..., "summary": ...}`` (paths inside ``out_dir``).

    Raises
    ------
    ocp.runfolder.RunFolderError
        If ``out_dir`` cannot be used (see :class:`ocp.runfolder.Run`).
    """
    with Run(out_dir) as run:
        names = {k: p.name for k, p in write_files(nominal, run.dir).items()}
        out = run.commit("summary.json")
    return {k: out / name for k, name in names.items()}


def write_failure_files(folder: str | os.PathLike, error: BaseException,
                        partial: Nominal | Mapping | None = None) -> dict[str, Path]:
    """Write ``FAILED.json`` and, if given, ``nominal.partial.csv`` into ``folder`` as they are.

    ``partial`` is a :class:`Nominal` or a mapping with ``"t"`` and columns (which may hold
    NaN, to show where a solve broke).
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    status = getattr(error, "status", None)
    record = {"error_type": type(error).__name__, "message": str(error),
              "time": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "versions": library_versions()}
    if isinstance(partial, Nominal):
        record["partial_meta"] = partial.meta.to_dict()
        status = status or partial.meta.status
        t, columns = partial.t, dict(partial.columns)
    elif partial is not None:
        columns = {k: np.asarray(v, dtype=float) for k, v in partial.items() if k != "t"}
        t = np.asarray(partial["t"], dtype=float)
    try:
        record["status"] = Status(status).value if status else Status.FAILED.value
    except ValueError:
        record["status"] = Status.FAILED.value
    if partial is not None:
        paths["partial_csv"] = write_csv(out / "nominal.partial.csv", t, columns)
        record["partial_file"] = paths["partial_csv"].name
    paths["failed"] = write_json(out / "FAILED.json", record)
    return paths


def write_failure(out_dir: str | os.PathLike, error: BaseException,
                  partial: Nominal | Mapping | None = None) -> dict[str, Path]:
    """Make ``out_dir`` a failed run: ``FAILED.json`` and, if given, the partial result.

    Swapped in whole like :func:`write`, so nothing of an earlier run (summary, CSV, figures)
    survives beside it.  See :func:`write_failure_files` for ``partial``.
    """
    with Run(out_dir) as run:
        names = {k: p.name for k, p in write_failure_files(run.dir, error, partial).items()}
        out = run.commit("FAILED.json")
    return {k: out / name for k, name in names.items()}


def read(out_dir: str | os.PathLike) -> Nominal:
    """Read the nominal written by :func:`write` in ``out_dir`` (exact round trip).

    Every file listed in the manifest of ``summary.json`` is checked (size and SHA-256)
    before anything is read.

    Raises
    ------
    FileNotFoundError
        If there is no complete result (no ``summary.json``); a ``FAILED.json`` is quoted.
    ocp.runfolder.ManifestError
        If a file is missing or does not match the manifest (the file is named), or there is
        no manifest.
    ValueError
        If ``summary.json`` and ``nominal.npz`` disagree.
    """
    out = Path(out_dir)
    if not (out / "summary.json").is_file():
        failed = out / "FAILED.json"
        why = ""
        if failed.is_file():
            with contextlib.suppress(ValueError, OSError):
                rec = json.loads(failed.read_text(encoding="utf-8"))
                why = f": the run failed ({rec.get('error_type')}: {rec.get('message')})"
        raise FileNotFoundError(f"no complete nominal in {out} (summary.json missing){why}")
    summary = verify(out, "summary.json")
    if "nominal.npz" not in summary["manifest"]:
        raise ManifestError(f"{out}: the manifest of summary.json does not list nominal.npz")
    with np.load(out / "nominal.npz", allow_pickle=False) as data:
        head = json.loads(str(data[_META_KEY]))
        t = data["t"]
        columns = {name: data[name] for name in head["columns"]}
    if summary.get("N") != t.size or [c["name"] for c in summary["columns"]] != head["columns"]:
        raise ValueError(f"{out}: summary.json does not match nominal.npz (N or columns differ)")
    return Nominal(t=t, columns=columns, units=head["units"],
                   phases=tuple(Phase(**p) for p in head["phases"]), space=head["space"],
                   nodes=tuple(head["nodes"]), contacts=tuple(head["contacts"]),
                   meta=Meta.from_dict(head["meta"]))
