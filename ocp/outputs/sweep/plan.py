"""The variants of a sweep: grids, lists, their product, or a sample of a box; each one a spec.

``--set PATH=VALUES`` gives one swept leaf (:mod:`ocp.outputs.sweep.paths`) and its values:

- ``a:b:n``: ``n`` values evenly spaced from ``a`` to ``b`` inclusive (``n ≥ 2``);
- ``a,b,c``: a list; a single number is a list of one.

Without a sample, the variants are the cartesian product of the lists (the first ``--set``
varies slowest).  With ``--sample latin:N`` or ``--sample random:N`` each ``--set`` is a box
``low:high`` and the variants are ``N`` points of that box: a Latin hypercube (scipy's
``qmc.LatinHypercube``) or independent uniform draws, both from ``--seed``.

A :class:`Plan` is lazy: making it checks the paths, the budget (:mod:`ocp.outputs.sweep.limits`, from
the axes' counts alone) and the integer leaves, and builds no variant.  Variant ``i`` is made
when it is asked for: its values set into the spec data, validated like a spec file
(:func:`ocp.spec.parse`), with its spec hash and its key (the hash of the spec hash and the
method's settings: the identity a rerun skips by).  A variant that is not a valid spec carries
the error instead, and the sweep records it as an ``invalid`` row.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ocp.errors import SpecError
from ocp.core.interrupts import check_interrupted
from ocp.spec import Spec, parse
from ocp.outputs.sweep.limits import check_budget, check_integer_leaf
from ocp.outputs.sweep.paths import leaf_value, parse_path, set_leaf, without_leaves

SAMPLERS = ("latin", "random")


class Axis:
    """One swept leaf: its path and its values (a list), its grid ``(a, b, n)``, or its box.

    A grid's values are made only when they are read (:attr:`values`), so that its count
    (:attr:`count`) can be checked against the budget first.
    """

    def __init__(self, path: str, values=(), grid: tuple[float, float, int] | None = None):
        self.path = path
        self.grid = grid
        if grid is None:
            self.__dict__["values"] = tuple(values)

    @cached_property
    def values(self) -> tuple[float, ...]:
        """The values, in order (a box: ``(low, high)``)."""
        a, b, n = self.grid
        return tuple(float(v) for v in np.linspace(a, b, n))

    @property
    def count(self) -> int:
        """The number of values (without making them)."""
        return self.grid[2] if self.grid is not None else len(self.values)

    def __repr__(self) -> str:
        return f"Axis({self.path!r}, {'grid=' + repr(self.grid) if self.grid else repr(self.values)})"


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


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SpecError(where, f"expected a number, got {text.strip()!r}") from None
    if not math.isfinite(value):
        raise SpecError(where, f"expected a finite number, got {text.strip()!r}")
    return value


def parse_set(text: str, box: bool = False) -> Axis:
    """One ``--set PATH=VALUES`` (``box``: ``PATH=LOW:HIGH``, for a sample).

    Raises
    ------
    SpecError
        Named ``--set PATH``, saying what was expected.
    """
    path, sep, values = str(text).partition("=")
    path, values = path.strip(), values.strip()
    if not sep or not path or not values:
        raise SpecError("--set", f"expected PATH=VALUES (e.g. object.mass=20:40:11), got {text!r}")
    parse_path(path)
    where = f"--set {path}"
    parts = values.split(":")
    if box:
        if len(parts) != 2:
            raise SpecError(where, f"expected a box LOW:HIGH for a sample, got {values!r}")
        low, high = (_number(p, where) for p in parts)
        if not high > low:
            raise SpecError(where, f"expected LOW < HIGH, got {values!r}")
        return Axis(path, (low, high))
    if len(parts) == 3:
        a, b = _number(parts[0], where), _number(parts[1], where)
        try:
            n = int(parts[2])
        except ValueError:
            raise SpecError(where, f"expected a whole count n in a:b:n, got {parts[2]!r}") from None
        if n < 2:
            raise SpecError(where, f"expected n >= 2 in a:b:n, got {n}")
        return Axis(path, grid=(a, b, n))
    if len(parts) != 1:
        raise SpecError(where, f"expected a:b:n or a list a,b,c, got {values!r}")
    return Axis(path, tuple(_number(p, where) for p in values.split(",")))


def parse_sample(text: str | None) -> tuple[str, int] | None:
    """``latin:N`` / ``random:N`` → ``(kind, N)``; None stays None."""
    if text is None:
        return None
    kind, _, count = str(text).partition(":")
    if kind not in SAMPLERS:
        raise SpecError("--sample", f"expected latin:N or random:N, got {text!r}")
    try:
        n = int(count)
    except ValueError:
        n = 0
    if n < 1:
        raise SpecError("--sample", f"expected a positive whole number of points, got {text!r}")
    return kind, n


def _check_axes(axes: list[Axis]) -> None:
    if not axes:
        raise SpecError("--set", "expected at least one --set PATH=VALUES")
    paths = [a.path for a in axes]
    if len(set(paths)) != len(paths):
        dup = next(p for p in paths if paths.count(p) > 1)
        raise SpecError(f"--set {dup}", "given twice; expected each path once")


def _counts(axes: list[Axis], sample) -> tuple[dict[str, int], str]:
    if sample is not None:
        return {"--sample": sample[1]}, "--sample"
    return {a.path: a.count for a in axes}, "--set"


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
    _check_axes(axes)
    total = check_budget(*_counts(axes, sample))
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
    """

    def __init__(self, spec: Spec, data: dict, axes: list[Axis], method: str, sample, seed: int,
                 options: dict | None):
        _check_axes(axes)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SpecError("--seed", f"expected a whole number >= 0, got {seed!r}")
        leaves = [leaf_value(data, a.path) for a in axes]  # a path that names no number, before the count
        self._total = check_budget(*_counts(axes, sample))
        self.spec, self.data, self.axes, self.method = spec, data, list(axes), method
        self.options = options or {}
        self.paths = [a.path for a in axes]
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
        From :func:`parse_set`.
    method : {"book", "collocation"}
    sample : (kind, N), optional
        From :func:`parse_sample`; None for the grid product.
    seed : int
        The sample's seed.
    options : dict, optional
        The method's settings (part of each variant's key).

    Raises
    ------
    SpecError
        A path given twice or naming no number of the spec, too many variants or too much
        memory for their rows (:func:`ocp.outputs.sweep.limits.check_budget`), or a value an integer
        leaf cannot take.  A variant that is not a valid spec raises nothing here: it carries
        its error (:attr:`Variant.error`).
    """
    return Plan(spec, data, axes, method, sample, seed, options)


def base_dir_of(spec: Spec) -> Path:
    """The folder a worker resolves the spec's relative files from (absolute)."""
    return Path(spec.base_dir).resolve()
