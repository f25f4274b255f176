"""The variants of a sweep: the base spec's data with its swept leaves set, each one a spec.

Without a sample, the variants are the cartesian product of the axes' lists (:mod:`ocp.spec.axes`;
the first ``--set`` varies slowest).  With ``--sample latin:N`` or ``--sample random:N`` they
are ``N`` points of the axes' box: a Latin hypercube (scipy's ``qmc.LatinHypercube``) or
independent uniform draws, both from ``--seed``.

A :class:`Plan` is lazy: making it checks the paths, the budget (from the axes' counts alone)
and the integer leaves, and builds no variant.  Variant ``i`` is made when it is asked for: its
values set into the spec data (:func:`set_leaf`), validated like a spec file
(:func:`ocp.spec.parse`), with its spec hash and its key (the hash of the spec hash and the
method's settings: the identity a rerun skips by).  A variant that is not a valid spec carries
the error instead, and the sweep records it as an ``invalid`` row.

This is the sweep's spec-level part; running the variants, their table, figures and figures
of merit are :mod:`ocp.outputs.sweep`'s, which read a plan's :class:`Variant` data, its
:class:`Base` and its units, never the spec.
"""
from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ocp.core.interrupts import check_interrupted
from ocp.errors import SpecError
from ocp.spec import Spec, parse
from ocp.spec.axes import Axis, check_axes, check_budget, check_integer_leaf, counts
from ocp.spec.leaves import get_leaf, holder, leaf_value, parse_path

__all__ = ["Base", "Plan", "Variant", "plan", "points", "set_leaf", "structure_hash", "variant_key",
           "without_leaves"]


def set_leaf(data: dict, path: str, value: float) -> dict:
    """A deep copy of ``data`` with the number at ``path`` replaced by ``value``.

    An integer leaf stays an integer when ``value`` is integral (an interval count), else the
    leaf becomes a float.
    """
    get_leaf(data, path)  # checks the path and the leaf
    tokens = parse_path(path)
    out = copy.deepcopy(data)
    box = holder(out, tokens, path)
    was_int = isinstance(box[tokens[-1]], int)
    box[tokens[-1]] = int(value) if was_int and float(value).is_integer() else float(value)
    return out


def without_leaves(data: dict, paths) -> dict:
    """``data`` with the leaves at ``paths`` replaced by a marker: what the structure hash reads."""
    out = copy.deepcopy(data)
    for path in paths:
        tokens = parse_path(path)
        holder(out, tokens, path)[tokens[-1]] = "<swept>"
    return out


@dataclass(frozen=True)
class Variant:
    """One point of the sweep, validated.

    Attributes
    ----------
    index : int
        Its position in the plan (0-based).
    params : dict
        Swept path → value (SI units of the spec).
    data : dict
        The full spec data of this variant (what a worker receives).
    spec_hash : str
        :attr:`ocp.spec.Spec.hash` of the variant ('' when it is not a valid spec).
    key : str
        16 hex digits: the hash of ``spec_hash`` and the method's settings (of the data, for an
        invalid variant).
    error : str
        Why the variant is not a valid spec ('' when it is).
    """

    index: int
    params: dict
    data: dict = field(repr=False)
    spec_hash: str
    key: str
    error: str = ""


@dataclass(frozen=True)
class Base:
    """The base spec of a sweep, as the sweep's record and its workers need it.

    Attributes
    ----------
    name, hash : str
        The base spec's name and :attr:`ocp.spec.Spec.hash`.
    source : str
        Its file ('' when it came from data).
    folder : Path
        Its folder, absolute: where a worker resolves the variants' relative files.
    """

    name: str
    hash: str
    source: str
    folder: Path


def _sample(axes: list[Axis], sample: tuple[str, int], seed: int) -> np.ndarray:
    kind, n = sample
    low = np.array([a.values[0] for a in axes])
    high = np.array([a.values[1] for a in axes])
    if kind == "latin":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(axes), seed=seed).random(n)
    else:
        unit = np.random.default_rng(seed).random((n, len(axes)))
    return low + unit * (high - low)


def _grid_point(axes: list[Axis], i: int) -> tuple[float, ...]:
    out = []
    for a in reversed(axes):  # the last axis varies fastest
        i, r = divmod(i, a.count)
        out.append(a.values[r])
    return tuple(reversed(out))


def points(axes: list[Axis], sample: tuple[str, int] | None = None, seed: int = 0) -> list[tuple[float, ...]]:
    """The parameter points: the grid product, or ``sample`` points of the axes' boxes (checked
    against the budget first)."""
    check_axes(axes)
    total = check_budget(*counts(axes, sample))
    if sample is None:
        return [_grid_point(axes, i) for i in range(total)]
    return [tuple(float(v) for v in row) for row in _sample(axes, sample, seed)]


def variant_key(spec_hash: str, method: str, options: dict | None = None) -> str:
    """The identity of one variant's run: its spec and the method's settings."""
    text = json.dumps({"spec": spec_hash, "method": method, "options": options or {}}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def structure_hash(data: dict, paths) -> str:
    """SHA-256 (16 hex digits) of the spec data with the swept leaves removed.

    Variants with one structure hash differ only in the swept numbers: what a worker may reuse
    between them (the imports, the arms' URDF models) is keyed by it.
    """
    text = json.dumps(without_leaves(data, paths), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Plan:
    """The variants of a sweep, made one at a time (see the module's description).

    A sequence: ``len(plan)``, ``plan[i]`` (variant ``i``, validated now) and iteration in
    plan order, which checks for a signal (:func:`ocp.core.interrupts.check_interrupted`) at each
    variant.  Build it with :func:`plan`.

    Attributes
    ----------
    paths : list of str
        The swept leaves, in ``--set`` order.
    base : Base
        The base spec's name, hash, file and folder.
    """

    def __init__(self, spec: Spec, data: dict, axes: list[Axis], method: str, sample, seed: int,
                 options: dict | None):
        check_axes(axes)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SpecError("--seed", f"expected a whole number >= 0, got {seed!r}")
        leaves = [leaf_value(data, a.path) for a in axes]  # a path that names no number, before the count
        self._total = check_budget(*counts(axes, sample))
        self.spec, self.data, self.axes, self.method = spec, data, list(axes), method
        self.options = options or {}
        self.paths = [a.path for a in axes]
        self.base = Base(spec.name, spec.hash, spec._source, Path(spec.base_dir).resolve())
        self._sampled = None if sample is None else _sample(axes, sample, seed)
        for k, (a, leaf) in enumerate(zip(axes, leaves)):
            if isinstance(leaf, int) and not isinstance(leaf, bool):
                check_integer_leaf(a.path, a.values if self._sampled is None else self._sampled[:, k])

    def __len__(self) -> int:
        return self._total

    def point(self, i: int) -> tuple[float, ...]:
        """The swept values of variant ``i`` (nothing built)."""
        if self._sampled is not None:
            return tuple(float(v) for v in self._sampled[i])
        return _grid_point(self.axes, i)

    def scales(self) -> list[float]:
        """Each swept leaf's span over the plan (1 where it has none), from the axes alone."""
        if self._sampled is not None:
            span = self._sampled.max(axis=0) - self._sampled.min(axis=0)
        else:
            span = [max(a.values) - min(a.values) for a in self.axes]
        return [float(x) if x > 0 and np.isfinite(x) else 1.0 for x in span]

    def units(self) -> dict[str, str]:
        """Unit code of every swept path the spec layer can name (:func:`ocp.spec.parameters.parameters_of`:
        ``kg``, ``N/m``, ``N*m/rad``...); a path it does not support is left out."""
        from ocp.spec.parameters import parameters_of

        out = {}
        for path in self.paths:
            try:
                out[path] = parameters_of(self.spec, [path]).items[0].unit
            except SpecError:
                continue
        return out

    def __getitem__(self, i: int) -> Variant:
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"a plan is indexed by a whole number, got {type(i).__name__}")
        if i < 0:
            i += self._total
        if not 0 <= i < self._total:
            raise IndexError(f"variant {i} of a plan of {self._total}")
        return self._variant(int(i))

    def __iter__(self):
        for i in range(self._total):
            check_interrupted()
            yield self._variant(i)

    def _variant(self, index: int) -> Variant:
        varied = self.data
        for path, value in zip(self.paths, self.point(index)):
            varied = set_leaf(varied, path, value)
        params = {p: leaf_value(varied, p) for p in self.paths}  # as the variant's spec has it
        try:
            vspec = parse(varied, self.spec.base_dir, self.spec._source)
        except SpecError as err:
            text = json.dumps(varied, sort_keys=True, default=str)
            data_hash = "data:" + hashlib.sha256(text.encode()).hexdigest()[:16]
            return Variant(index, params, varied, "", variant_key(data_hash, self.method, self.options), str(err))
        return Variant(index, params, varied, vspec.hash, variant_key(vspec.hash, self.method, self.options))


def plan(spec: Spec, data: dict, axes: list[Axis], method: str, sample=None, seed: int = 0,
         options: dict | None = None) -> Plan:
    """The variants of the sweep, checked against the budget; none is built yet.

    Parameters
    ----------
    spec : Spec
        The base spec, validated (its folder resolves URDF and table files).
    data : dict
        Its data (``spec.model_dump(mode="json")`` or the parsed YAML).
    axes : list of Axis
        From :func:`ocp.spec.axes.parse_set`.
    method : {"book", "collocation"}
    sample : (kind, N), optional
        From :func:`ocp.spec.axes.parse_sample`; None for the grid product.
    seed : int
        The sample's seed.
    options : dict, optional
        The method's settings (part of each variant's key).

    Raises
    ------
    SpecError
        A path given twice or naming no number of the spec, too many variants or too much
        memory for their rows (:func:`ocp.spec.axes.check_budget`), or a value an integer
        leaf cannot take.  A variant that is not a valid spec raises nothing here: it carries
        its error (:attr:`Variant.error`).
    """
    return Plan(spec, data, axes, method, sample, seed, options)
