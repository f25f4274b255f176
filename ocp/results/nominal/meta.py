"""The metadata of a nominal: solver status, phases, timings, residuals, scales, versions."""
from __future__ import annotations

import contextlib
import dataclasses
import enum
import importlib
import importlib.metadata
import math
import platform
from types import MappingProxyType
from typing import Mapping, Sequence

from ocp.core import caches

# Unit codes of the columns (ASCII) as a person reads them.
PRETTY_UNITS: Mapping[str, str] = MappingProxyType({"N*m": "N·m", "m/s^2": "m/s²", "rad/s^2": "rad/s²"})


def with_unit(value: float, unit: str | Sequence[str] = "", fmt: str = ".3g") -> str:
    """``value`` and its unit for a message meant for a person, e.g. ``"0.126 m/s"``.

    Parameters
    ----------
    value : float
    unit : str or sequence of str
        A column unit code (``"m/s"``, ``"N*m"``, ...; ``""`` or ``"1"`` for none), or several
        when the value may be any of them (a Newton residual row is a force or a moment):
        they are joined with "or".
    fmt : str
        Format of the number.
    """
    units = [unit] if isinstance(unit, str) else list(unit)
    shown = list(dict.fromkeys(PRETTY_UNITS.get(u, u) for u in units if u not in ("", "1")))
    return f"{value:{fmt}}" + (" " + " or ".join(shown) if shown else "")

class Status(str, enum.Enum):
    """Solver outcome.  Only ``SOLVED`` is ok: "acceptable" is kept apart on purpose."""

    SOLVED = "solved"
    ACCEPTABLE = "acceptable"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    NAN = "nan"
    FAILED = "failed"
    INACCURATE = "inaccurate"  # solved, but short of a tolerance: the mesh's refinement budget ran out,
    # or a load distribution left a written torque above its effort limit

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
    for ocp) without importing them, else from the module's ``__version__``; read once per
    process (reading the distributions' metadata has a cost that would otherwise be paid once per
    nominal: benchmarks/RESULTS.md, "Measurements behind the code's choices").
    """
    return dict(_library_versions())


@caches.memoize("nominal.library_versions", 1)
def _library_versions() -> tuple[tuple[str, str], ...]:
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
    return tuple(found.items())


def _frozen_floats(name: str, values: Mapping, nonnegative: bool = False) -> Mapping[str, float]:
    out = {}
    for key, value in dict(values).items():
        value = float(value)
        if not math.isfinite(value) or (nonnegative and value < 0):
            raise ValueError(f"meta.{name}[{key!r}]: expected a finite"
                             f"{' non-negative' if nonnegative else ''} number, got {value}")
        out[str(key)] = value
    return MappingProxyType(out)


def _plain(value, where: str):
    """A JSON-ready copy of ``value`` (dicts, lists, str, int, finite floats), refused otherwise."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{where}[{k!r}]") for k, v in value.items()}
    if isinstance(value, (list, tuple)) or getattr(value, "ndim", 0) == 1:
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, int) or getattr(value, "dtype", None) is not None and getattr(value.dtype, "kind", "") in "iu":
        return int(value)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value}")
    return value


#: The mappings written to summary.json only when set (``reference: loaded`` runs, distributed phases
#: with a whole-horizon stage), so that every other summary stays as it was.
_WHEN_SET = ("reference", "distribution")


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
    spec_file : str
        The absolute path of that spec's file, when it was read from one ("" otherwise): what
        ``ocp animate DIR`` and readers of a result folder load again (checked by the hash).
    iterations : int or None
        Solver iterations, None where there is no iterative solver.
    timings : mapping of str to float
        Wall times (s), e.g. ``{"setup": 0.4, "solve": 0.5}``.
    residuals : mapping of str to float
        Independently recomputed constraint violations, in physical units (m, N, ...).
    scales : mapping of str to float
        What residuals are measured against, e.g. ``force_scale`` (N): the largest force in the
        nominal (or the largest weight), which ``equilibrium_relative`` divides by.  Not a
        residual.
    messages : tuple of str
        Warnings and notes meant for a person.
    mesh : mapping
        The collocation mesh and its history (empty for other methods): ``kind`` ("adaptive" or
        "fixed"), ``tol`` (N, N·m), ``edges`` (the final mesh points, s), ``intervals`` (per
        phase) and ``history``, one entry per solve with ``intervals`` (per phase),
        ``worst_residual`` (N or N·m, output grid and interval midpoints), ``output_residual``
        (N or N·m, output grid), ``force_scale`` (N) and ``seconds``.
    reference : mapping
        With ``reference: loaded`` (empty otherwise): every node's measured pose, the derived
        unloaded pose, their displacement and elastic force, the fixed node and the statics
        variant (:meth:`ocp.methods.book.loaded.LoadedReference.record`).
    versions : mapping of str to str
        Library versions, filled by :func:`library_versions` by default.
    distribution : mapping
        Per ``forces: distributed`` phase (by name) whose load distribution ran its whole-horizon
        stage (:mod:`ocp.distribution.horizon`): ``passes`` (the one whose forces were kept),
        ``passes_made``, ``pass_seconds`` (each pass: its QP and the book on its forces),
        ``smoothing``, ``smoothing_time`` (s), and the ``start`` and ``end`` conditions
        (:mod:`ocp.distribution.smoothing`).  Empty otherwise, and then left out of
        :meth:`to_dict`.
    """

    method: str
    status: Status
    spec_name: str = ""
    spec_hash: str = ""
    spec_file: str = ""
    iterations: int | None = None
    timings: Mapping[str, float] = dataclasses.field(default_factory=dict)
    residuals: Mapping[str, float] = dataclasses.field(default_factory=dict)
    scales: Mapping[str, float] = dataclasses.field(default_factory=dict)
    messages: tuple[str, ...] = ()
    versions: Mapping[str, str] = dataclasses.field(default_factory=library_versions)
    mesh: Mapping = dataclasses.field(default_factory=dict)
    reference: Mapping = dataclasses.field(default_factory=dict)
    distribution: Mapping = dataclasses.field(default_factory=dict)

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
        set_("scales", _frozen_floats("scales", self.scales, nonnegative=True))
        set_("messages", tuple(str(m) for m in self.messages))
        set_("versions", MappingProxyType({str(k): str(v) for k, v in dict(self.versions).items()}))
        for key in ("mesh", *_WHEN_SET):
            set_(key, MappingProxyType(_plain(dict(getattr(self, key)), f"meta.{key}")))

    def to_dict(self) -> dict:
        """JSON-ready plain dict (floats keep their exact ``repr``)."""
        return {"method": self.method, "spec_name": self.spec_name, "spec_hash": self.spec_hash,
                "spec_file": self.spec_file, "status": self.status.value, "iterations": self.iterations,
                "timings": dict(self.timings), "residuals": dict(self.residuals),
                "scales": dict(self.scales), "messages": list(self.messages), "versions": dict(self.versions),
                "mesh": _plain(dict(self.mesh), "meta.mesh"),
                **{key: _plain(dict(getattr(self, key)), f"meta.{key}") for key in _WHEN_SET if getattr(self, key)}}

    @classmethod
    def from_dict(cls, data: Mapping) -> "Meta":
        """Inverse of :meth:`to_dict`."""
        return cls(**{**data, "messages": tuple(data.get("messages", ()))})
