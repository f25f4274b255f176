"""The variants of a sweep as data: the base spec's data with its swept leaves set.

Without a sample, the variants are the cartesian product of the axes' lists (:mod:`ocp.spec.axes`;
the first ``--set`` varies slowest, :func:`points`).  With ``--sample latin:N`` or
``--sample random:N`` they are ``N`` points of the axes' box: a Latin hypercube (scipy's
``qmc.LatinHypercube``) or independent uniform draws, both from ``--seed``.

A :class:`Variant` is one point: its values set into the spec data (:func:`set_leaf`), its spec
hash and its key (:func:`variant_key`: the hash of the spec hash and the method's settings, the
identity a rerun skips by), or the error that makes it no valid spec.  The plan that makes
them one at a time, validating each as a spec, is the command line's
(:mod:`ocp.cli.plan`); running them, their table, figures and figures of merit are
:mod:`ocp.outputs.sweep`'s, which read a plan's variants, its :class:`Base` and its units.
"""
from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ocp.spec.axes import Axis, check_axes, check_sweep_budget, counts
from ocp.spec.leaves import get_leaf, holder, parse_path

__all__ = ["Base", "Variant", "grid_point", "points", "sample_points", "set_leaf", "structure_hash",
           "variant_key", "without_leaves"]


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


def sample_points(axes: list[Axis], sample: tuple[str, int], seed: int) -> np.ndarray:
    """The ``sample`` points (rows) of the axes' boxes, drawn from ``seed``."""
    kind, n = sample
    low = np.array([a.values[0] for a in axes])
    high = np.array([a.values[1] for a in axes])
    if kind == "latin":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(axes), seed=seed).random(n)
    else:
        unit = np.random.default_rng(seed).random((n, len(axes)))
    return low + unit * (high - low)


def grid_point(axes: list[Axis], i: int) -> tuple[float, ...]:
    """Point ``i`` of the axes' grid product (the last axis varies fastest)."""
    out = []
    for a in reversed(axes):  # the last axis varies fastest
        i, r = divmod(i, a.count)
        out.append(a.values[r])
    return tuple(reversed(out))


def points(axes: list[Axis], sample: tuple[str, int] | None = None, seed: int = 0) -> list[tuple[float, ...]]:
    """The parameter points: the grid product, or ``sample`` points of the axes' boxes (checked
    against the budget first)."""
    check_axes(axes)
    total = check_sweep_budget(*counts(axes, sample))
    if sample is None:
        return [grid_point(axes, i) for i in range(total)]
    return [tuple(float(v) for v in row) for row in sample_points(axes, sample, seed)]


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
