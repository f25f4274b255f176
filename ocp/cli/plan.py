"""The plan of ``ocp sweep``: its variants made from the base spec's data, each validated as a spec.

A :class:`Plan` is lazy: making it checks the paths, the budget (:mod:`ocp.spec.axes`, from the
axes' counts alone) and the integer leaves, and builds no variant.  Variant ``i`` is made when
it is asked for: its values set into the spec data (:func:`ocp.spec.variants.set_leaf`),
validated like a spec file (:func:`ocp.spec.parse`), with its spec hash and its key
(:func:`ocp.spec.variants.variant_key`: the identity a rerun skips by).  A variant that is not a
valid spec carries the error instead, and the sweep records it as an ``invalid`` row.

Making specs is the spec's boundary, so it is here, with the command line; the sweep itself
(:func:`ocp.outputs.sweep.sweep`) runs a plan's variants and reads its
:class:`~ocp.spec.variants.Base` and :meth:`Plan.units`, never the spec.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ocp.core.interrupts import check_interrupted
from ocp.errors import SpecError
from ocp.spec import Spec, parse
from ocp.spec.axes import Axis, check_axes, check_integer_leaf, check_sweep_budget, counts
from ocp.spec.leaves import leaf_value
from ocp.spec.variants import Base, Variant, grid_point, sample_points, set_leaf, variant_key

__all__ = ["Plan", "plan"]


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
        self._total = check_sweep_budget(*counts(axes, sample))
        self.spec, self.data, self.axes, self.method = spec, data, list(axes), method
        self.options = options or {}
        self.paths = [a.path for a in axes]
        self.base = Base(spec.name, spec.hash, spec._source, Path(spec.base_dir).resolve())
        self._sampled = None if sample is None else sample_points(axes, sample, seed)
        for k, (a, leaf) in enumerate(zip(axes, leaves)):
            if isinstance(leaf, int) and not isinstance(leaf, bool):
                check_integer_leaf(a.path, a.values if self._sampled is None else self._sampled[:, k])

    def __len__(self) -> int:
        return self._total

    def point(self, i: int) -> tuple[float, ...]:
        """The swept values of variant ``i`` (nothing built)."""
        if self._sampled is not None:
            return tuple(float(v) for v in self._sampled[i])
        return grid_point(self.axes, i)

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
        memory for their rows (:func:`ocp.spec.axes.check_sweep_budget`), or a value an integer
        leaf cannot take.  A variant that is not a valid spec raises nothing here: it carries
        its error (:attr:`~ocp.spec.variants.Variant.error`).
    """
    return Plan(spec, data, axes, method, sample, seed, options)
