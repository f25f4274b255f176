"""Differences between two nominals (e.g. book vs collocation), per column and per phase.

``compare(a, b)`` evaluates ``b − a`` on ``a``'s grid (``b`` linearly interpolated if the
grids differ) for every column the two share, and reports max |b − a| and the RMS, overall and
per phase of ``a``, in the column's units.  Kinks at phase boundaries (a profile switching)
can be masked with ``boundary_exclusion``; what was masked is reported.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ocp.results.nominal import Nominal, Phase, atomic_path, write_json

KIND_TITLES = {"Y": "node positions", "dY": "node velocities", "ddY": "node accelerations",
               "F": "contact forces", "q": "joint positions", "dq": "joint velocities",
               "ddq": "joint accelerations", "tau": "joint torques"}


@dataclasses.dataclass(frozen=True)
class Stat:
    """Max |b − a| (at time ``t_at_max``, s) and RMS over ``n`` samples; None when n = 0."""

    max_abs: float | None
    rms: float | None
    t_at_max: float | None
    n: int

    @classmethod
    def of(cls, t: np.ndarray, diff: np.ndarray, mask: np.ndarray) -> "Stat":
        """Statistics of ``diff[mask]``."""
        if not mask.any():
            return cls(None, None, None, 0)
        d = np.abs(diff[mask])
        k = int(np.argmax(d))
        return cls(float(d[k]), float(np.sqrt(np.mean(d**2))), float(t[mask][k]), int(mask.sum()))


@dataclasses.dataclass(frozen=True)
class Row:
    """Differences of one column: overall and per phase (by phase name)."""

    name: str
    kind: str
    unit: str
    overall: Stat
    phases: Mapping[str, Stat]


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`; all differences are ``b − a`` in the columns' units.

    Attributes
    ----------
    labels : (str, str)
        Names of ``a`` and ``b`` in the report.
    rows : tuple of Row
        One per common column, in ``a``'s order.
    phases : tuple of Phase
        ``a``'s phases, the partition the per-phase statistics use.
    boundary_exclusion : float
        Half-width (s) of the masked window around each interior phase boundary.
    excluded : mapping of str to int
        Samples of ``a``'s grid left out, per phase and ``"all"`` (boundary windows and, if
        ``b`` is shorter, samples outside ``b``'s time span).
    windows : tuple of (float, float)
        The masked time windows (s).
    interpolated : bool
        True if ``b`` was interpolated onto ``a``'s grid.
    only_a, only_b : tuple of str
        Columns present in only one of the two.
    info : mapping
        Methods, statuses, spec hashes, grid sizes of ``a`` and ``b``; notes.
    """

    labels: tuple[str, str]
    rows: tuple[Row, ...]
    phases: tuple[Phase, ...]
    boundary_exclusion: float
    excluded: Mapping[str, int]
    windows: tuple[tuple[float, float], ...]
    interpolated: bool
    only_a: tuple[str, ...]
    only_b: tuple[str, ...]
    info: Mapping

    def row(self, name: str) -> Row:
        """The row of column ``name``."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(f"no common column {name!r}")

    def to_dict(self) -> dict:
        """Plain, JSON-ready dict."""
        return {"labels": list(self.labels), "difference": f"{self.labels[1]} - {self.labels[0]}",
                "boundary_exclusion": self.boundary_exclusion, "windows": [list(w) for w in self.windows],
                "excluded": dict(self.excluded), "interpolated": self.interpolated,
                "phases": [dataclasses.asdict(p) for p in self.phases],
                "only_a": list(self.only_a), "only_b": list(self.only_b), "info": _plain(self.info),
                "rows": [{"name": r.name, "kind": r.kind, "unit": r.unit,
                          "overall": dataclasses.asdict(r.overall),
                          "phases": {k: dataclasses.asdict(s) for k, s in r.phases.items()}}
                         for r in self.rows]}

    def to_json(self) -> str:
        """The comparison as indented JSON."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def to_markdown(self) -> str:
        """A report: header, then one table per quantity kind (Y, dY, ddY, F, q, ..., tau)."""
        a, b = self.labels
        ia, ib = self.info["a"], self.info["b"]
        lines = [f"# Comparison: {b} − {a}", "",
                 "| | " + f"{a} | {b} |", "|---|---|---|"]
        for key in ("method", "status", "spec_hash", "N"):
            lines.append(f"| {key} | {ia[key]} | {ib[key]} |")
        real = self.info.get("realizability")
        if real is not None:
            from ocp.outputs.realizability import cell

            lines.append(f"| realizable (forward simulation) | {cell(real.get(a))} | {cell(real.get(b))} |")
        lines += ["", f"Differences are {b} − {a}, evaluated on {a}'s grid"
                  + (f" ({b} linearly interpolated)." if self.interpolated else " (same grid).")]
        lines.append(f"Phases (of {a}): " + ", ".join(
            f"{p.name} [{p.t_start:g}, {p.t_end:g}] s" for p in self.phases) + ".")
        if self.windows:
            spans = ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in self.windows)
            lines.append(f"Excluded around phase boundaries (±{self.boundary_exclusion:g} s): "
                         f"{spans} s.")
        if self.excluded.get("all"):
            per = ", ".join(f"{k}: {v}" for k, v in self.excluded.items() if k != "all")
            lines.append(f"Samples excluded: {self.excluded['all']} in all ({per}).")
        for note in self.info.get("notes", ()):
            lines.append(f"Note: {note}")
        if self.only_a or self.only_b:
            lines.append(f"Only in {a}: {', '.join(self.only_a) or '—'}. "
                         f"Only in {b}: {', '.join(self.only_b) or '—'}.")
        names = [p.name for p in self.phases]
        head = ("| column | unit | max \\|Δ\\| | at t [s] | RMS | "
                + " | ".join(f"{n}: max \\|Δ\\| / RMS" for n in names) + " |")
        rule = "|---|---|---:|---:|---:|" + "---:|" * len(names)
        for kind in _kind_order({r.kind for r in self.rows}):
            lines += ["", f"## {kind}: {KIND_TITLES.get(kind, 'other')}", "", head, rule]
            for r in (r for r in self.rows if r.kind == kind):
                o = r.overall
                cells = [f"`{r.name}`", r.unit, _num(o.max_abs), _num(o.t_at_max if o.max_abs else None, "{:.4g}"),
                         _num(o.rms)]
                cells += [f"{_num(r.phases[n].max_abs)} / {_num(r.phases[n].rms)}" for n in names]
                lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"


def compare(a: Nominal, b: Nominal, boundary_exclusion: float = 0.0,
            labels: tuple[str, str] | None = None, system=None, realizable: tuple | None = None) -> Comparison:
    """Differences ``b − a`` of every common column, overall and per phase of ``a``.

    Parameters
    ----------
    a, b : Nominal
        Reference and candidate.  ``b`` is linearly interpolated onto ``a``'s grid if the grids
        differ; samples of ``a`` outside ``b``'s time span are left out (and counted).
    boundary_exclusion : float
        Samples within this distance (s) of an interior phase boundary of ``a`` are left out.
    labels : (str, str), optional
        Report names; default the two methods (``"a"``/``"b"`` appended if equal).
    system : System, optional
        The system of both (:func:`ocp.pipeline.system_of`); where it has ``forces: distributed``
        phases the notes give each
        nominal's squeeze deviation (:func:`ocp.distribution.measures.squeeze_deviation`: the load
        distribution's objective, the collocation's ``internal_force`` term), the per-sample QP's
        optimum on its own motion (both N²·s), how far its accelerations are from the derivatives
        of its rates, and the distribution's own note (QPs, time, active bounds).
    realizable : (dict, dict), optional
        The forward simulation's verdict on ``a`` and ``b``
        (:func:`ocp.outputs.realizability.realizability`): ``info["realizability"]`` by label,
        and the row "realizable" of the report.

    Raises
    ------
    ValueError
        If a common column has different units, or nothing is left to compare.
    """
    if boundary_exclusion < 0:
        raise ValueError(f"boundary_exclusion: expected >= 0 s, got {boundary_exclusion}")
    if labels is None:
        labels = (a.meta.method, b.meta.method)
        if labels[0] == labels[1]:
            labels = (f"{labels[0]} (a)", f"{labels[1]} (b)")
    common = [n for n in a.columns if n in b.columns]
    clash = [f"{n}: {a.units[n]} vs {b.units[n]}" for n in common if a.units[n] != b.units[n]]
    if clash:
        raise ValueError(f"units differ between a and b: {clash}")
    same_grid = a.t.shape == b.t.shape and np.array_equal(a.t, b.t)
    in_span = (a.t >= b.t[0]) & (a.t <= b.t[-1])
    keep = in_span & ~a.boundary_mask(boundary_exclusion)
    if not keep.any():
        raise ValueError(f"nothing to compare: a's grid [{a.t[0]}, {a.t[-1]}] s and b's "
                         f"[{b.t[0]}, {b.t[-1]}] s leave no samples")
    masks = {p.name: keep & a.phase_mask(p.name) for p in a.phases}
    excluded = {"all": int((~keep).sum())}
    excluded |= {p.name: int((a.phase_mask(p.name) & ~keep).sum()) for p in a.phases}
    rows = []
    for name in common:
        vb = b[name] if same_grid else np.interp(a.t, b.t, b[name])
        diff = vb - a[name]
        rows.append(Row(name, name.split(".")[0], a.units[name], Stat.of(a.t, diff, keep),
                        MappingProxyType({k: Stat.of(a.t, diff, m) for k, m in masks.items()})))
    windows = tuple((bd - boundary_exclusion, bd + boundary_exclusion)
                    for bd in a.boundaries()) if boundary_exclusion > 0 else ()
    notes = []
    if a.meta.spec_hash != b.meta.spec_hash:
        notes.append("the two nominals come from different specs (spec hashes differ)")
    if [p.name for p in a.phases] != [p.name for p in b.phases]:
        notes.append(f"phases differ; {labels[0]}'s phases are used")
    if not in_span.all():
        notes.append(f"{int((~in_span).sum())} samples of {labels[0]} lie outside "
                     f"{labels[1]}'s time span")
    if system is not None:
        notes += _distribution_notes(system, a, b, labels)
    side = lambda n: {"method": n.meta.method, "status": n.meta.status.value,  # noqa: E731
                      "spec_hash": n.meta.spec_hash, "N": int(n.t.size)}
    return Comparison(tuple(labels), tuple(rows), a.phases, float(boundary_exclusion),
                      MappingProxyType(excluded), windows, not same_grid,
                      tuple(n for n in a.columns if n not in b.columns),
                      tuple(n for n in b.columns if n not in a.columns),
                      MappingProxyType({"a": side(a), "b": side(b), "notes": tuple(notes),
                                        **({"realizability": dict(zip(labels, realizable))} if realizable else {})}))


def _distribution_notes(system, a: Nominal, b: Nominal, labels) -> list[str]:
    """Per nominal, in N²·s: its squeeze deviation, and the per-sample QP's optimum on its own
    motion (one problem: a nominal within the limits cannot be below it); the arms' rate
    consistency says whether its torques are those of a motion the arms can make."""
    if not system.distributed:
        return []
    from ocp.distribution.measures import on_own_motion, rate_consistency, squeeze_deviation  # SciPy: only here
    from ocp.errors import OcpError

    out = []
    for label, nom in zip(labels, (a, b)):
        dev = squeeze_deviation(system, nom)
        how = next((m for m in nom.meta.messages if "forces distributed by" in m), None)
        line = (f"{label}: squeeze deviation ∫Σ|W^½(R₀ᵀF_f − ŵ_f)|² dt = "
                + ", ".join(f"{v:.6g} N²·s in {k!r}" for k, v in dev.items())
                + (f" ({how})" if how else f" ({nom.meta.method}: its follower forces are its own)"))
        if any(nom.names(f"q.{name}.") for name in system.armed):
            try:
                qp = on_own_motion(system, nom)
                line += "; the per-sample QP on its own motion: " + ", ".join(
                    f"{d.deviation:.6g} N²·s in {k!r}" for k, d in qp.items())
            except OcpError as err:  # the QP may have no solution on another method's motion
                line += f"; the per-sample QP on its own motion: none ({err})"
            rates = rate_consistency(system, nom)
            worst = max(rates, key=rates.get)
            line += (f"; accelerations against the rates' derivatives: worst {rates[worst]:.3g} "
                     f"in {worst!r} (m/s², rad/s²)")
        out.append(line)
    return out


def write(comparison: Comparison, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``comparison.md`` and ``comparison.json`` into ``out_dir`` (atomically)."""
    out = Path(out_dir)
    with atomic_path(out / "comparison.md") as tmp:
        tmp.write_text(comparison.to_markdown(), encoding="utf-8")
    return {"markdown": out / "comparison.md",
            "json": write_json(out / "comparison.json", comparison.to_dict())}


def _kind_order(kinds: set[str]) -> list[str]:
    known = [k for k in KIND_TITLES if k in kinds]
    return known + sorted(kinds - set(known))


def _num(x: float | None, fmt: str = "{:.3e}") -> str:
    return "—" if x is None or not math.isfinite(x) else fmt.format(x)


def _plain(obj):
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    return obj
