"""What a sweep varies: its ``--set`` axes and ``--sample``, and what they may ask for.

``--set PATH=VALUES`` gives one swept leaf (:mod:`ocp.spec.leaves`) and its values:

- ``a:b:n``: ``n`` values evenly spaced from ``a`` to ``b`` inclusive (``n ≥ 2``);
- ``a,b,c``: a list; a single number is a list of one.

With ``--sample latin:N`` or ``--sample random:N`` each ``--set`` is a box ``low:high`` instead.

Checked before any variant is built or any folder touched:

- the **variant budget**: the number of variants (the product of the axes' counts, or the
  sample's size) and an estimate of the memory the sweep process holds for them (each finished
  row in the journal's index and again in the table, its CSV and Parquet buffers), against
  :data:`MAX_VARIANTS` (``OCP_SWEEP_MAX_VARIANTS`` raises it) and the memory budget of
  :mod:`ocp.spec.budget` (``--memory-budget``).  Both are known from the axes alone, so a grid of
  10⁸ points is refused at once instead of being built;
- the **integer leaves**: a leaf the spec file writes as an integer (an interval count, an
  iteration limit) stays an integer in every variant, so each of its values must be a whole
  number within the C ``int`` range the solvers read it into.

Every refusal is a :class:`~ocp.errors.SpecError` named by the flag (the command line exits 2).
"""
from __future__ import annotations

import math
import os
from functools import cached_property

import numpy as np

from ocp.core.interrupts import check_interrupted
from ocp.errors import SpecError
from ocp.spec.leaves import parse_path

__all__ = ["Axis", "C_INT", "ENV_MAX_VARIANTS", "MAX_VARIANTS", "ROW_BYTES", "SAMPLERS", "check_axes",
           "check_integer_leaf", "check_sweep_budget", "counts", "max_variants", "parse_sample", "parse_set"]

SAMPLERS = ("latin", "random")
MAX_VARIANTS = 100_000
ENV_MAX_VARIANTS = "OCP_SWEEP_MAX_VARIANTS"
# bytes the sweep process holds per variant: its row in the journal's index and in the table
# (two dicts of about 30 entries), the CSV text and the Parquet columns built from them
ROW_BYTES = 12_000
C_INT = (-(2**31), 2**31 - 1)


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


def check_axes(axes: list[Axis]) -> None:
    """Refuse no axis at all, or a path given twice."""
    if not axes:
        raise SpecError("--set", "expected at least one --set PATH=VALUES")
    paths = [a.path for a in axes]
    if len(set(paths)) != len(paths):
        dup = next(p for p in paths if paths.count(p) > 1)
        raise SpecError(f"--set {dup}", "given twice; expected each path once")


def counts(axes: list[Axis], sample) -> tuple[dict[str, int], str]:
    """What makes the number of variants, and the flag a refusal of it is named by."""
    if sample is not None:
        return {"--sample": sample[1]}, "--sample"
    return {a.path: a.count for a in axes}, "--set"


def max_variants() -> int:
    """The variant limit: ``OCP_SWEEP_MAX_VARIANTS`` from the environment, else :data:`MAX_VARIANTS`."""
    raw = os.environ.get(ENV_MAX_VARIANTS, "").strip()
    if not raw:
        return MAX_VARIANTS
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1:
        raise SpecError(ENV_MAX_VARIANTS, f"expected a positive whole number of variants, got {raw!r}")
    return value


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_sweep_budget(counts: dict[str, int], flag: str) -> int:
    """The number of variants, or SpecError when it or its memory is over the budget.

    Parameters
    ----------
    counts : dict
        What makes the count: each ``--set`` path with its number of values (their product is
        the count), or ``{"--sample": N}``.
    flag : str
        The flag the refusal is named by (``--set`` or ``--sample``).
    """
    from ocp.spec.budget import budget_bytes

    total = math.prod(counts.values()) if counts else 0
    limit, memory = max_variants(), budget_bytes()
    estimate = total * ROW_BYTES
    if total <= limit and estimate <= memory:
        return total
    made = " × ".join(f"{n} ({p})" for p, n in counts.items())
    raise SpecError(flag, f"expected at most {limit} variants ({ENV_MAX_VARIANTS}) and at most "
                    f"{_gb(memory)} of sweep rows in memory (--memory-budget), got {total} variants "
                    f"[{made}] needing about {_gb(estimate)}")


def check_integer_leaf(path: str, values) -> None:
    """Refuse a value that an integer leaf cannot take (not whole, or beyond the C ``int`` range)."""
    lo, hi = C_INT
    for i, v in enumerate(values):
        if i % 4096 == 0:
            check_interrupted()
        if not (math.isfinite(v) and float(v).is_integer() and lo <= v <= hi):
            raise SpecError(f"--set {path}", f"expected whole numbers from {lo} to {hi} (the spec file "
                            f"writes this leaf as an integer), got {v:.6g}")
