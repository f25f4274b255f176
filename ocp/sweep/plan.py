"""The variants of a sweep: grids, lists, their product, or a sample of a box; each one a spec.

``--set PATH=VALUES`` gives one swept leaf (:mod:`ocp.sweep.paths`) and its values:

- ``a:b:n``: ``n`` values evenly spaced from ``a`` to ``b`` inclusive (``n ≥ 2``);
- ``a,b,c``: a list; a single number is a list of one.

Without a sample, the variants are the cartesian product of the lists (the first ``--set``
varies slowest).  With ``--sample latin:N`` or ``--sample random:N`` each ``--set`` is a box
``low:high`` and the variants are ``N`` points of that box: a Latin hypercube (scipy's
``qmc.LatinHypercube``) or independent uniform draws, both from ``--seed``.

Every variant is validated like a spec file (:func:`ocp.spec.parse` of the modified data)
before anything runs, and carries its spec hash and its key (the hash of the spec hash and
the method's settings: the identity a rerun skips by).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..spec import Spec, parse
from .paths import get_leaf, leaf_value, parse_path, set_leaf, without_leaves

SAMPLERS = ("latin", "random")


@dataclass(frozen=True)
class Axis:
    """One swept leaf: its path and its values (a grid), or its box (a sample)."""

    path: str
    values: tuple[float, ...]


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
        :attr:`ocp.spec.Spec.hash` of the variant.
    key : str
        16 hex digits: the hash of ``spec_hash`` and the method's settings.
    """

    index: int
    params: dict
    data: dict = field(repr=False)
    spec_hash: str
    key: str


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
        return Axis(path, tuple(float(v) for v in np.linspace(a, b, n)))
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


def points(axes: list[Axis], sample: tuple[str, int] | None = None, seed: int = 0) -> list[tuple[float, ...]]:
    """The parameter points: the grid product, or ``sample`` points of the axes' boxes."""
    if not axes:
        raise SpecError("--set", "expected at least one --set PATH=VALUES")
    paths = [a.path for a in axes]
    if len(set(paths)) != len(paths):
        dup = next(p for p in paths if paths.count(p) > 1)
        raise SpecError(f"--set {dup}", "given twice; expected each path once")
    if sample is None:
        return [tuple(p) for p in itertools.product(*(a.values for a in axes))]
    kind, n = sample
    low = np.array([a.values[0] for a in axes])
    high = np.array([a.values[1] for a in axes])
    if kind == "latin":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(axes), seed=seed).random(n)
    else:
        unit = np.random.default_rng(seed).random((n, len(axes)))
    return [tuple(float(v) for v in row) for row in low + unit * (high - low)]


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


def plan(spec: Spec, data: dict, axes: list[Axis], method: str, sample=None, seed: int = 0,
         options: dict | None = None) -> list[Variant]:
    """Every variant of the sweep, each validated as a spec.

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
        A path that names no number of the spec, or a variant that is not a valid spec: the
        YAML path and the variant's values are named.
    """
    for a in axes:
        get_leaf(data, a.path)
    out = []
    for index, values in enumerate(points(axes, sample, seed)):
        varied = data
        for a, value in zip(axes, values):
            varied = set_leaf(varied, a.path, value)
        params = {a.path: leaf_value(varied, a.path) for a in axes}  # as the variant's spec has it
        try:
            vspec = parse(varied, spec.base_dir, spec._source)
        except SpecError as err:
            given = ", ".join(f"{p}={v:.6g}" for p, v in params.items())
            raise SpecError(err.path, f"{err.message} (in the variant {given})") from None
        out.append(Variant(index, params, varied, vspec.hash, variant_key(vspec.hash, method, options)))
    return out


def base_dir_of(spec: Spec) -> Path:
    """The folder a worker resolves the spec's relative files from (absolute)."""
    return Path(spec.base_dir).resolve()
