"""The nominal: a frozen, named, sampled result with units, and its CSV/NPZ/JSON files.

Every method (book, collocation) returns a :class:`Nominal`; compare, plots and the CLI read
nothing else.  Column names are the contract between modules:

- ``Y.<node>.<coord>``, ``dY.<node>.<coord>``, ``ddY.<node>.<coord>`` for every node
  (contacts first, object last), in m / rad and their time derivatives;
- ``F.<contact>.<coord>``: the world-frame force (N) or moment (N*m) that the contact applies
  to the elastic network;
- ``q.<arm>.<joint>``, ``dq.``, ``ddq.``, ``tau.<arm>.<joint>`` once kinematics are known.

A result folder holds one complete run or says it doesn't: :func:`write` and
:func:`write_failure` build the run in a private folder and swap it in whole
(:mod:`ocp.runfolder`), and ``summary.json`` lists every file with its SHA-256, which
:func:`read` checks.  Nothing is pickled.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import enum
import importlib
import importlib.metadata
import io
import json
import math
import os
import platform
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .runfolder import ManifestError, Run, atomic_path, verify, write_json  # noqa: F401 (re-exported)

COORDS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "line": ("z",),
    "planar": ("x", "z", "ry"),
    "spatial": ("x", "y", "z", "rx", "ry", "rz"),
})
ROTATIONAL = frozenset({"rx", "ry", "rz"})
NODE_KINDS = ("Y", "dY", "ddY")
JOINT_KINDS = ("q", "dq", "ddq", "tau")
UNITS = frozenset({"m", "rad", "m/s", "rad/s", "m/s^2", "rad/s^2", "N", "N*m", "1"})
# Per kind: the admissible units, translational first (joint kinds: prismatic, revolute).
_KIND_UNITS = {"Y": ("m", "rad"), "dY": ("m/s", "rad/s"), "ddY": ("m/s^2", "rad/s^2"),
               "F": ("N", "N*m"), "q": ("m", "rad"), "dq": ("m/s", "rad/s"),
               "ddq": ("m/s^2", "rad/s^2"), "tau": ("N", "N*m")}
_META_KEY = "__nominal__"
FORMAT_VERSION = 2  # 2: summary.json carries a manifest of the run's files


class Status(str, enum.Enum):
    """Solver outcome.  Only ``SOLVED`` is ok: "acceptable" is kept apart on purpose."""

    SOLVED = "solved"
    ACCEPTABLE = "acceptable"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    NAN = "nan"
    FAILED = "failed"

    @property
    def ok(self) -> bool:
        """True only for :attr:`SOLVED`."""
        return self is Status.SOLVED


@dataclasses.dataclass(frozen=True)
class Phase:
    """A named time interval ``[t_start, t_end]`` (s) of the task, e.g. gripping."""

    name: str
    t_start: float
    t_end: float

    def __post_init__(self):
        object.__setattr__(self, "t_start", float(self.t_start))
        object.__setattr__(self, "t_end", float(self.t_end))
        if not (math.isfinite(self.t_start) and math.isfinite(self.t_end)):
            raise ValueError(f"phase {self.name!r}: times must be finite, got "
                             f"[{self.t_start}, {self.t_end}]")
        if not self.t_end > self.t_start:
            raise ValueError(f"phase {self.name!r}: expected t_end > t_start, got "
                             f"[{self.t_start}, {self.t_end}] s")


def library_versions() -> dict[str, str]:
    """Versions of python, numpy, scipy, casadi, pinocchio and ocp; missing packages omitted.

    Versions come from the installed distributions (``pin`` for pinocchio, ``ocp-nominals``
    for ocp) without importing them, else from the module's ``__version__``.
    """
    found = {"python": platform.python_version()}
    for name, dists in (("numpy", ("numpy",)), ("scipy", ("scipy",)), ("casadi", ("casadi",)),
                        ("pinocchio", ("pin", "pinocchio")), ("ocp", ("ocp-nominals",))):
        for dist in dists:
            with contextlib.suppress(importlib.metadata.PackageNotFoundError):
                found[name] = importlib.metadata.version(dist)
                break
        else:
            # Not installed as a distribution (e.g. run from a source tree): ask the module.
            with contextlib.suppress(ImportError):
                version = getattr(importlib.import_module(name), "__version__", None)
                if version is not None:
                    found[name] = str(version)
    # This package itself is always recorded, even when run from an uninstalled source tree.
    found.setdefault("ocp", "unknown (not installed)")
    return found


def _frozen_floats(name: str, values: Mapping, nonnegative: bool = False) -> Mapping[str, float]:
    out = {}
    for key, value in dict(values).items():
        value = float(value)
        if not math.isfinite(value) or (nonnegative and value < 0):
            raise ValueError(f"meta.{name}[{key!r}]: expected a finite"
                             f"{' non-negative' if nonnegative else ''} number, got {value}")
        out[str(key)] = value
    return MappingProxyType(out)


@dataclasses.dataclass(frozen=True)
class Meta:
    """How a nominal was made.

    Parameters
    ----------
    method : str
        ``"book"``, ``"collocation"``, ...
    status : Status or str
        Solver outcome.
    spec_name, spec_hash : str
        The spec it was computed from.
    iterations : int or None
        Solver iterations, None where there is no iterative solver.
    timings : mapping of str to float
        Wall times (s), e.g. ``{"setup": 0.4, "solve": 0.5}``.
    residuals : mapping of str to float
        Independently recomputed constraint violations, in physical units (m, N, ...).
    messages : tuple of str
        Warnings and notes meant for a person.
    versions : mapping of str to str
        Library versions, filled by :func:`library_versions` by default.
    """

    method: str
    status: Status
    spec_name: str = ""
    spec_hash: str = ""
    iterations: int | None = None
    timings: Mapping[str, float] = dataclasses.field(default_factory=dict)
    residuals: Mapping[str, float] = dataclasses.field(default_factory=dict)
    messages: tuple[str, ...] = ()
    versions: Mapping[str, str] = dataclasses.field(default_factory=library_versions)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("status", Status(self.status))
        if self.iterations is not None:
            if int(self.iterations) != self.iterations or self.iterations < 0:
                raise ValueError(f"meta.iterations: expected a non-negative int or None, "
                                 f"got {self.iterations!r}")
            set_("iterations", int(self.iterations))
        set_("timings", _frozen_floats("timings", self.timings, nonnegative=True))
        set_("residuals", _frozen_floats("residuals", self.residuals))
        set_("messages", tuple(str(m) for m in self.messages))
        set_("versions", MappingProxyType({str(k): str(v) for k, v in dict(self.versions).items()}))

    def to_dict(self) -> dict:
        """JSON-ready plain dict (floats keep their exact ``repr``)."""
        return {"method": self.method, "spec_name": self.spec_name, "spec_hash": self.spec_hash,
                "status": self.status.value, "iterations": self.iterations,
                "timings": dict(self.timings), "residuals": dict(self.residuals),
                "messages": list(self.messages), "versions": dict(self.versions)}

    @classmethod
    def from_dict(cls, data: Mapping) -> "Meta":
        """Inverse of :meth:`to_dict`."""
        return cls(**{**data, "messages": tuple(data.get("messages", ()))})


def _column_unit_error(name: str, unit: str, nodes, contacts, coords) -> str | None:
    """Why ``name``/``unit`` break the naming contract, or None."""
    if unit not in UNITS:
        return f"unit {unit!r} of {name!r} is not one of {sorted(UNITS)}"
    parts = name.split(".")
    kind = parts[0]
    if kind not in _KIND_UNITS:
        return None
    if len(parts) != 3:
        return f"column {name!r}: expected '{kind}.<name>.<coordinate>'"
    if kind in JOINT_KINDS:
        return None if unit in _KIND_UNITS[kind] else (
            f"column {name!r}: expected unit in {_KIND_UNITS[kind]}, got {unit!r}")
    owners = nodes if kind in NODE_KINDS else contacts
    if parts[1] not in owners:
        return f"column {name!r}: {parts[1]!r} is not one of {tuple(owners)}"
    if parts[2] not in coords:
        return f"column {name!r}: coordinate {parts[2]!r} is not one of {coords}"
    expected = _KIND_UNITS[kind][parts[2] in ROTATIONAL]
    return None if unit == expected else f"column {name!r}: expected unit {expected!r}, got {unit!r}"


@dataclasses.dataclass(frozen=True, eq=False)
class Nominal:
    """Nominal trajectories on a time grid: named columns with units, phases and metadata.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing times (s).
    columns : mapping of str to array_like, shape (N,)
        Ordered columns (see the module docstring for names).  Stored as read-only copies.
    units : mapping of str to str
        Unit of every column, one of :data:`UNITS`.
    phases : tuple of Phase
        Task phases, each inside ``[t[0], t[-1]]``.
    space : {"line", "planar", "spatial"}
        Fixes :attr:`coords`.
    nodes : tuple of str
        Node names, contacts first, object last.
    contacts : tuple of str
        Contact names (the leading entries of ``nodes``).
    meta : Meta
        How the nominal was made.

    Raises
    ------
    ValueError
        On any inconsistency; a non-finite value names the column and the first bad time.
    """

    t: np.ndarray
    columns: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    phases: tuple[Phase, ...]
    space: str
    nodes: tuple[str, ...]
    contacts: tuple[str, ...]
    meta: Meta

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        if self.space not in COORDS:
            raise ValueError(f"space: expected one of {tuple(COORDS)}, got {self.space!r}")
        set_("nodes", tuple(self.nodes))
        set_("contacts", tuple(self.contacts))
        set_("phases", tuple(self.phases))
        if len(set(self.nodes)) != len(self.nodes):
            raise ValueError(f"nodes: names must be unique, got {self.nodes}")
        if self.nodes[:len(self.contacts)] != self.contacts or len(self.nodes) != len(self.contacts) + 1:
            raise ValueError(f"nodes: expected the contacts {self.contacts} followed by the "
                             f"object, got {self.nodes}")
        t = _readonly(self.t, "t")
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t: expected a 1-D array of at least 2 times, got shape {t.shape}")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise ValueError(f"t: expected strictly increasing times, but t[{bad[0] + 1}] = "
                             f"{float(t[bad[0] + 1])!r} s follows t[{bad[0]}] = "
                             f"{float(t[bad[0]])!r} s")
        set_("t", t)
        units = dict(self.units)
        columns = {}
        for name, values in dict(self.columns).items():
            if name == "t" or name.startswith("__"):
                raise ValueError(f"column name {name!r} is reserved")
            arr = _readonly(values, name)
            if arr.shape != t.shape:
                raise ValueError(f"column {name!r}: expected shape {t.shape} like t, got {arr.shape}")
            nonfinite = np.flatnonzero(~np.isfinite(arr))
            if nonfinite.size:
                k = nonfinite[0]
                raise ValueError(f"column {name!r}: non-finite value {arr[k]} at t = {float(t[k])!r} s "
                                 f"(index {k}; {nonfinite.size} bad samples)")
            if name not in units:
                raise ValueError(f"column {name!r} has no unit")
            msg = _column_unit_error(name, units[name], self.nodes, self.contacts, self.coords)
            if msg:
                raise ValueError(msg)
            columns[name] = arr
        extra = set(units) - set(columns)
        if extra:
            raise ValueError(f"units given for missing columns {sorted(extra)}")
        required = [f"{k}.{n}.{c}" for k in NODE_KINDS for n in self.nodes for c in self.coords]
        required += [f"F.{n}.{c}" for n in self.contacts for c in self.coords]
        missing = [name for name in required if name not in columns]
        if missing:
            raise ValueError(f"missing columns {missing[:6]}{' ...' if len(missing) > 6 else ''}")
        set_("columns", MappingProxyType(columns))
        set_("units", MappingProxyType({name: units[name] for name in columns}))
        tol = 1e-9 * max(1.0, float(t[-1] - t[0]))
        if len({p.name for p in self.phases}) != len(self.phases):
            raise ValueError(f"phases: names must be unique, got {[p.name for p in self.phases]}")
        for p in self.phases:
            if p.t_start < t[0] - tol or p.t_end > t[-1] + tol:
                raise ValueError(f"phase {p.name!r} [{p.t_start}, {p.t_end}] s is not inside "
                                 f"the grid [{float(t[0])}, {float(t[-1])}] s")
        if not isinstance(self.meta, Meta):
            raise ValueError(f"meta: expected a Meta, got {type(self.meta).__name__}")

    def __repr__(self) -> str:
        return (f"Nominal(method={self.meta.method!r}, status={self.meta.status.value!r}, "
                f"space={self.space!r}, N={self.t.size}, t=[{float(self.t[0])}, "
                f"{float(self.t[-1])}] s, {len(self.columns)} columns, "
                f"phases={[p.name for p in self.phases]})")

    @property
    def coords(self) -> tuple[str, ...]:
        """Coordinate names of :attr:`space`."""
        return COORDS[self.space]

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns start with "
                           f"{sorted({n.split('.')[0] + '.' for n in self.columns})}") from None

    def names(self, prefix: str = "") -> tuple[str, ...]:
        """Column names starting with ``prefix`` (e.g. ``"Y."``, ``"tau."``), in order."""
        return tuple(name for name in self.columns if name.startswith(prefix))

    def block(self, kind: str, node: str) -> np.ndarray:
        """Array (N, n) of ``kind`` in {Y, dY, ddY, F} at ``node``, columns in :attr:`coords`."""
        if kind not in NODE_KINDS + ("F",):
            raise ValueError(f"kind: expected one of {NODE_KINDS + ('F',)}, got {kind!r}")
        owners = self.contacts if kind == "F" else self.nodes
        if node not in owners:
            raise ValueError(f"{kind}: expected a node in {owners}, got {node!r}")
        return np.column_stack([self.columns[f"{kind}.{node}.{c}"] for c in self.coords])

    def with_columns(self, columns: Mapping[str, np.ndarray], units: Mapping[str, str]) -> "Nominal":
        """A new nominal with ``columns`` appended (names must be new)."""
        clash = [name for name in columns if name in self.columns]
        if clash:
            raise ValueError(f"columns already present: {clash}")
        return dataclasses.replace(self, columns={**self.columns, **columns},
                                   units={**self.units, **units})

    def with_meta(self, **changes) -> "Nominal":
        """A new nominal whose meta has ``changes`` (fields of :class:`Meta`)."""
        return dataclasses.replace(self, meta=dataclasses.replace(self.meta, **changes))

    def phase(self, name: str) -> Phase:
        """The phase called ``name``."""
        for p in self.phases:
            if p.name == name:
                return p
        raise KeyError(f"no phase {name!r}; phases are {[p.name for p in self.phases]}")

    def boundaries(self) -> tuple[float, ...]:
        """Phase boundaries strictly inside the grid (s), sorted."""
        edges = {e for p in self.phases for e in (p.t_start, p.t_end)}
        return tuple(sorted(e for e in edges if self.t[0] < e < self.t[-1]))

    def phase_mask(self, name: str, exclude_boundaries_dt: float = 0.0) -> np.ndarray:
        """Boolean mask of the samples in phase ``name`` (closed interval).

        Samples with ``|t - b| <= exclude_boundaries_dt`` (s, inclusive to within rounding)
        for any interior boundary ``b``
        of :meth:`boundaries` are dropped; the grid ends are not boundaries.
        """
        p = self.phase(name)
        mask = (self.t >= p.t_start) & (self.t <= p.t_end)
        return mask & ~self.boundary_mask(exclude_boundaries_dt)

    def boundary_mask(self, dt: float) -> np.ndarray:
        """Boolean mask of samples within ``dt`` (s) of an interior phase boundary."""
        if dt < 0:
            raise ValueError(f"exclude_boundaries_dt: expected >= 0 s, got {dt}")
        near = np.zeros(self.t.shape, dtype=bool)
        if dt > 0:
            for b in self.boundaries():
                # Inclusive to within rounding, so a window of k steps drops the same count
                # of samples on both sides of b.
                near |= np.abs(self.t - b) <= dt * (1 + 1e-9)
        return near

    def sample(self, name: str, t_query) -> np.ndarray:
        """Column ``name`` linearly interpolated at ``t_query`` (s), inside the grid only."""
        tq = np.asarray(t_query, dtype=float)
        if tq.size and (tq.min() < self.t[0] or tq.max() > self.t[-1]):
            raise ValueError(f"sample({name!r}): times [{float(tq.min())}, {float(tq.max())}] s "
                             f"leave the grid [{float(self.t[0])}, {float(self.t[-1])}] s; "
                             "no extrapolation")
        return np.interp(tq, self.t, self[name])

    def equals(self, other: "Nominal") -> bool:
        """Exact equality: same grid, columns (bitwise), units, order, phases and meta."""
        return (isinstance(other, Nominal) and np.array_equal(self.t, other.t)
                and list(self.columns) == list(other.columns)
                and all(np.array_equal(v, other.columns[k]) for k, v in self.columns.items())
                and dict(self.units) == dict(other.units) and self.phases == other.phases
                and (self.space, self.nodes, self.contacts) == (other.space, other.nodes, other.contacts)
                and self.meta.to_dict() == other.meta.to_dict())

    def header(self) -> dict:
        """Everything but the arrays, JSON-ready (what the NPZ stores beside them)."""
        return {"format_version": FORMAT_VERSION, "space": self.space, "nodes": list(self.nodes),
                "contacts": list(self.contacts), "coords": list(self.coords),
                "phases": [dataclasses.asdict(p) for p in self.phases],
                "units": dict(self.units), "columns": list(self.columns),
                "meta": self.meta.to_dict()}


def _readonly(values, name: str) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"column {name!r}: expected numbers ({exc})") from None
    arr.setflags(write=False)
    return arr


# ---------------------------------------------------------------------------- files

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
