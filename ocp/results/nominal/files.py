"""The files of a nominal: CSV, NPZ and ``summary.json`` in a run folder, and reading them back.

A result folder holds one complete run or says it doesn't: :func:`write` and
:func:`write_failure` build the run in a private folder and swap it in whole
(:mod:`ocp.results.runfolder`), and ``summary.json`` lists every file with its SHA-256, which
:func:`read` checks (:func:`ocp.results.folder_reader.read_verified`).  Nothing is pickled, and the
arrays of ``nominal.npz`` are checked against ``summary.json`` (names, dtype, shape, sizes)
before any of them is allocated, so a crafted archive cannot inflate into memory.
"""
from __future__ import annotations

import dataclasses
import datetime
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Mapping

import numpy as np

from ocp.results.folder_reader import NoRunError, Verified, read_verified
from ocp.results.runfolder import ManifestError, Run, atomic_path, write_json
from ocp.results.nominal.meta import Meta, Phase, Status, library_versions
from ocp.results.nominal.result import _META_KEY, FORMAT_VERSION, Nominal


STAGE1_CSV = "stage1.csv"  # the quasi-static motion of Stage 1 (ocp.results.stage1), when the run has one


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
    With a Stage 1 (``nominal.stage1``) also ``stage1.csv``, listed as ``"stage1"``.
    Returns ``{"csv": ..., "npz": ..., "summary": ...}`` (and ``"stage1"``).
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": write_csv(out / "nominal.csv", nominal.t, nominal.columns),
             "npz": out / "nominal.npz"}
    with atomic_path(paths["npz"]) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, t=nominal.t, **nominal.columns,
                 **{_META_KEY: np.array(json.dumps(nominal.header(), allow_nan=False))})
    if nominal.stage1 is not None:  # the quasi-static motion of the coordinated phases (ocp.results.stage1)
        paths["stage1"] = write_csv(out / STAGE1_CSV, nominal.stage1.t, nominal.stage1.columns)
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
    (:class:`ocp.results.runfolder.Run`), so whatever was in ``out_dir`` (an earlier run, a failure)
    is replaced at once.  ``summary.json`` lists every file with its SHA-256 and size.
    Returns ``{"csv": ..., "npz": ..., "summary": ...}`` (paths inside ``out_dir``).

    Raises
    ------
    ocp.results.runfolder.RunFolderError
        If ``out_dir`` cannot be used (see :class:`ocp.results.runfolder.Run`).
    """
    with Run(out_dir) as run:
        names = {k: p.name for k, p in write_files(nominal, run.dir).items()}
        out = run.commit("summary.json")
    return {k: out / name for k, name in names.items()}


def write_failure_files(folder: str | os.PathLike, error: BaseException,
                        partial: Nominal | Mapping | None = None,
                        spec_info: Mapping | None = None) -> dict[str, Path]:
    """Write ``FAILED.json`` and, if given, ``nominal.partial.csv`` into ``folder`` as they are.

    ``partial`` is a :class:`Nominal` or a mapping with ``"t"`` and columns (which may hold
    NaN, to show where a solve broke).  ``spec_info`` (``name``, ``hash``, ``file``, ...) says which
    spec failed, so that the failure can be reproduced from the folder alone.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    status = getattr(error, "status", None)
    record = {"error_type": type(error).__name__, "message": str(error),
              "time": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "versions": library_versions()}
    if spec_info is not None:
        record["spec"] = dict(spec_info)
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


#: Largest ``nominal.npz`` read (its arrays are stored, so this bounds the memory of a read).
MAX_NPZ_BYTES = 16 * 1024 ** 3
#: Largest header entry of ``nominal.npz`` (units, phases, metadata as JSON).
MAX_HEADER_BYTES = 64 * 1024 * 1024
_NPY_SLACK = 4096  # an .npy member's magic and header


def _member_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, where: Path):
    """(shape, dtype) from an .npy member's own header (nothing of its data is read)."""
    try:
        with zf.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            read = {(1, 0): np.lib.format.read_array_header_1_0,
                    (2, 0): np.lib.format.read_array_header_2_0}.get(version)
            if read is None:
                raise ValueError("version")
            shape, _fortran, dtype = read(fh)
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, SyntaxError, TypeError):
        raise ManifestError(f"{where}: member {info.filename!r} is not a readable .npy array") from None
    return shape, dtype


def check_npz(fh, where: Path, n: int, columns, meta_key: str = _META_KEY) -> None:
    """Refuse ``nominal.npz`` unless it holds exactly ``t`` and ``columns`` as float64 arrays of
    ``n`` samples and the header entry, each stored uncompressed and within its declared size.

    The check reads only the archive's directory and each member's ``.npy`` header, so that
    nothing is allocated from what an archive claims before the claim is known to fit.
    """
    try:
        zf = zipfile.ZipFile(fh)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        raise ManifestError(f"{where}: expected a NumPy .npz archive") from None
    with zf:
        infos = zf.infolist()
        names = [i.filename for i in infos]
        expected = {f"{c}.npy" for c in ("t", *columns, meta_key)}
        if len(names) != len(set(names)) or set(names) != expected:
            raise ManifestError(f"{where}: expected the arrays t, the {len(columns)} columns of "
                                "summary.json and the header, the archive holds others")
        total = 0
        for info in infos:
            shape, dtype = _member_header(zf, info, where)
            if info.filename == f"{meta_key}.npy":
                ok = shape == () and dtype.kind == "U" and dtype.itemsize <= MAX_HEADER_BYTES
                need = dtype.itemsize if ok else 0
            else:
                ok = shape == (n,) and dtype == np.dtype("<f8")
                need = 8 * n
            if not ok or not 0 <= info.file_size - need <= _NPY_SLACK:
                raise ManifestError(f"{where}: member {info.filename!r} declares {dtype.str} {shape}, "
                                    f"expected {'the header' if need == 0 else f'<f8 ({n},)'} as "
                                    "summary.json says, within its stored size")
            total += info.file_size
        if total > os.fstat(fh.fileno()).st_size:
            raise ManifestError(f"{where}: its arrays would inflate beyond the archive's own size "
                                "(nominal.npz is written uncompressed)")
    fh.seek(0)


def _failure_note(out: Path) -> str:
    """``: the run failed (…)`` from a checked ``FAILED.json``, else nothing."""
    try:
        rec = read_verified(out, "FAILED.json").record
    except ManifestError:
        return ""
    return f": the run failed ({str(rec.get('error_type'))[:40]}: {str(rec.get('message'))[:300]})"


def read(out_dir: str | os.PathLike, checked: Verified | None = None) -> Nominal:
    """Read the nominal written by :func:`write` in ``out_dir`` (exact round trip).

    Every file listed in the manifest of ``summary.json`` is checked (size and SHA-256) before
    anything is read, the folder must hold nothing else, and ``nominal.npz``'s arrays are
    checked against ``summary.json`` before they are allocated (:func:`check_npz`).

    Parameters
    ----------
    out_dir : path
    checked : Verified, optional
        ``out_dir`` already checked by :func:`ocp.results.folder_reader.read_verified`.

    Raises
    ------
    FileNotFoundError
        If there is no complete result (no ``summary.json``); a checked ``FAILED.json`` is quoted.
    ocp.results.runfolder.ManifestError
        If a file is missing, unlisted, does not match the manifest (the file is named), or
        ``nominal.npz`` does not hold what ``summary.json`` says.
    """
    out = Path(out_dir)
    if checked is None:
        try:
            checked = read_verified(out, "summary.json")
        except NoRunError as err:
            if not os.path.lexists(out / "summary.json"):
                raise NoRunError(f"no complete nominal in {out} (summary.json missing)"
                                 f"{_failure_note(out)}") from None
            raise err from None
    summary = checked.record
    if not checked.has("nominal.npz"):
        raise ManifestError(f"{out}: the manifest of summary.json does not list nominal.npz")
    n, cols = summary.get("N"), summary.get("columns")
    try:
        names = [str(c["name"]) for c in cols]
    except (TypeError, KeyError):
        names = None
    if type(n) is not int or n < 2 or names is None:
        raise ManifestError(f"{out / 'summary.json'}: expected N (a sample count) and columns")
    with checked.open("nominal.npz", MAX_NPZ_BYTES) as fh:
        check_npz(fh, out / "nominal.npz", n, names)
        try:
            with np.load(fh, allow_pickle=False) as data:
                head = json.loads(str(data[_META_KEY]))
                t = data["t"]
                columns = {name: data[name] for name in head["columns"]}
        except (ValueError, KeyError, TypeError, OSError, zipfile.BadZipFile) as err:
            raise ManifestError(f"{out / 'nominal.npz'}: expected the arrays and header that "
                                f"summary.json describes ({type(err).__name__})") from None
    if head["columns"] != names:
        raise ManifestError(f"{out}: summary.json does not match nominal.npz (columns differ)")
    nominal = Nominal(t=t, columns=columns, units=head["units"],
                      phases=tuple(Phase(**p) for p in head["phases"]), space=head["space"],
                      nodes=tuple(head["nodes"]), contacts=tuple(head["contacts"]),
                      meta=Meta.from_dict(head["meta"]))
    if checked.has(STAGE1_CSV):
        nominal = dataclasses.replace(nominal, stage1=_read_stage1(checked, out, nominal))
    return nominal


def _read_stage1(checked: Verified, out: Path, nominal: Nominal) -> Nominal:
    """``stage1.csv`` of a checked run as the nominal's Stage 1 (its phases: those its times span)."""
    with checked.open(STAGE1_CSV, MAX_NPZ_BYTES) as fh:
        text = fh.read().decode("utf-8")
    lines = text.splitlines()
    names = lines[0].split(",") if lines else []
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
        if names[:1] != ["t"] or data.shape[1] != len(names) or any(k not in nominal.units for k in names[1:]):
            raise ValueError("columns")
        t = data[:, 0]
        phases = tuple(p for p in nominal.phases if p.t_start >= t[0] - 1e-9 and p.t_end <= t[-1] + 1e-9)
        return Nominal(t=t, columns={k: data[:, j + 1] for j, k in enumerate(names[1:])},
                       units={k: nominal.units[k] for k in names[1:]}, phases=phases, space=nominal.space,
                       nodes=nominal.nodes, contacts=nominal.contacts, meta=nominal.meta)
    except (ValueError, IndexError) as err:
        raise ManifestError(f"{out / STAGE1_CSV}: expected the Stage-1 table of the nominal's columns "
                            f"({type(err).__name__}: {err})") from None
