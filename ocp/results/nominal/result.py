"""The :class:`Nominal`: a frozen, named, sampled result with units (see :mod:`ocp.results.nominal`)."""
from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ocp.core.space import COORDS
from ocp.results.nominal.meta import Meta, Phase

ROTATIONAL = frozenset({"rx", "ry", "rz"})
NODE_KINDS = ("Y", "dY", "ddY")
JOINT_KINDS = ("q", "dq", "ddq", "tau")
UNITS = frozenset({"m", "rad", "m/s", "rad/s", "m/s^2", "rad/s^2", "N", "N*m", "1"})
# Per kind: the admissible units, translational first (joint kinds: prismatic, revolute).
_KIND_UNITS = {"Y": ("m", "rad"), "dY": ("m/s", "rad/s"), "ddY": ("m/s^2", "rad/s^2"),
               "F": ("N", "N*m"), "q": ("m", "rad"), "dq": ("m/s", "rad/s"),
               "ddq": ("m/s^2", "rad/s^2"), "tau": ("N", "N*m")}


_META_KEY = "__nominal__"  # the NPZ entry holding the header
FORMAT_VERSION = 2  # 2: summary.json carries a manifest of the run's files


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
    stage1 : Nominal, optional
        Stage 1 of the coordinated motion phases on their output grid (:mod:`ocp.results.stage1`).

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
    stage1: "Nominal | None" = None  # the quasi-static motion of Stage 1 (ocp.results.stage1), if any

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
