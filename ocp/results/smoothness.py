"""Whether a nominal is one a controller can track: accelerations that are the derivatives of its
rates, and forces and torques that do not chatter from sample to sample.

Both are measured on the output grid, independently of the method that made the nominal:

- **rate consistency**: the largest |ẍ − d ẋ/dt| of every node (``ddY`` against ``dY``: twist
  rates against twists) and every arm (``ddq`` against ``dq``), d/dt by the fourth-order central
  difference, per owner and unit, relative to that block's largest |ẍ|.  The torques (259) take
  q̈ as given, so an acceleration that is not the derivative of the rate carries an inertial
  torque no motion of the arm produces.  A smooth nominal measures the difference's truncation
  error, (ωh)⁴/30 for a component of frequency ω on a step h.
- **chatter**: the largest |Δ²ₕf − ¼Δ²₂ₕf| of every force and torque column (its second difference
  at the grid's step against the one at twice the step, which agree to h⁴f⁗/4 on a smooth
  signal), relative to the column's range: (ωh)⁴/8 at most for a signal the grid resolves, of
  order 1 where an active set switches from sample to sample.

The samples next to a phase boundary are left out: a phase may start with a jump in its rates
(the book's velocity jumps) or accelerations.  A nominal beyond :data:`RATE_TOL` or
:data:`CHATTER_TOL` is not trackable: :func:`verdict` names the column and the time, and
:func:`ocp.results.acceptance.checked` then marks a solved nominal ``inaccurate``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["CHATTER_TOL", "RATE_TOL", "measure", "verdict"]

#: Largest |ẍ − d ẋ/dt| accepted, relative to the block's largest |ẍ|.
RATE_TOL = 0.02
#: Largest second difference of a force or torque accepted, relative to the column's range.
CHATTER_TOL = 0.05
# accelerations below this (m/s², rad/s²) count as rest: the relative measure takes it as its scale
_REST = 1e-6


def _interior(nominal) -> np.ndarray:
    t = nominal.t
    if t.size < 5:
        return np.zeros(t.shape, bool)
    keep = ~nominal.boundary_mask(2.5 * float(np.min(np.diff(t))))  # the stencils reach two samples
    keep[[0, 1, -2, -1]] = False
    step = np.diff(t)  # and only where the four steps of the stencil are the grid's own
    even = np.abs(step - np.median(step)) <= 1e-9 * max(1.0, float(np.abs(t).max()))
    keep[2:-2] &= even[:-3] & even[1:-2] & even[2:-1] & even[3:]
    return keep


def _derivative(x: np.ndarray, h: float) -> np.ndarray:
    """d x/dt by the fourth-order central difference on a step ``h`` (rows: samples; the two
    samples at each end are left zero, outside every stencil the measure reads)."""
    d = np.zeros_like(x)
    d[2:-2] = (x[:-4] - 8 * x[1:-3] + 8 * x[3:-1] - x[4:]) / (12 * h)
    return d


def _blocks(nominal, rate: str, acc: str, owner: str):
    """Per unit of ``owner``'s ``rate`` columns: (rate array, acceleration array, the columns)."""
    groups = {}
    for name in nominal.names(f"{rate}.{owner}."):
        groups.setdefault(nominal.units.get(name, ""), []).append(name)
    for names in groups.values():
        r = np.column_stack([nominal.columns[n] for n in names])
        a = np.column_stack([nominal.columns[acc + n[len(rate):]] for n in names])
        yield r, a, [acc + n[len(rate):] for n in names]


def measure(nominal) -> dict:
    """The smoothness of a nominal: ``rate`` and ``chatter`` (relative, worst over its columns),
    each with the column (``rate_column``, ``chatter_column``) and time (``rate_time``,
    ``chatter_time``, s) where it is worst; 0 where the grid is too short to tell."""
    t, keep = nominal.t, _interior(nominal)
    out = {"rate": 0.0, "rate_column": "", "rate_time": float("nan"),
           "chatter": 0.0, "chatter_column": "", "chatter_time": float("nan")}
    if not keep.any():
        return out
    owners = [("dY", "ddY", node) for node in nominal.nodes] + [("dq", "ddq", c) for c in nominal.contacts]
    h = float(np.median(np.diff(t)))
    for rate, acc, owner in owners:
        for r, a, names in _blocks(nominal, rate, acc, owner):
            err = np.abs(a - _derivative(r, h))[keep]
            scale = max(float(np.abs(a[keep]).max()), _REST)
            k, j = np.unravel_index(int(np.argmax(err)), err.shape)
            if err[k, j] / scale > out["rate"]:
                out.update(rate=float(err[k, j] / scale), rate_column=names[j], rate_time=float(t[keep][k]))
    for name in (*nominal.names("F."), *nominal.names("tau.")):
        f = nominal.columns[name]
        d2 = np.zeros_like(f)
        d2[2:-2] = (f[3:-1] - 2 * f[2:-2] + f[1:-3]) - 0.25 * (f[4:] - 2 * f[2:-2] + f[:-4])
        span = float(f.max() - f.min())
        if not np.isfinite(span) or span <= 1e-12 * max(1.0, float(np.abs(f).max())):
            continue  # a constant column cannot chatter
        k = int(np.argmax(np.abs(d2) * keep))
        if abs(d2[k]) / span > out["chatter"]:
            out.update(chatter=float(abs(d2[k]) / span), chatter_column=name, chatter_time=float(t[k]))
    return out


def verdict(m: dict) -> list[str]:
    """A message per measure beyond its tolerance (empty: the nominal is smooth)."""
    out = []
    if m["rate"] > RATE_TOL:
        out.append(f"not trackable: {m['rate_column']} is not the derivative of its rate at t = {m['rate_time']:.4g} s "
                   f"(|ẍ − dẋ/dt| {m['rate']:.3g} of its largest |ẍ|, tolerance {RATE_TOL:g})")
    if m["chatter"] > CHATTER_TOL:
        out.append(f"not trackable: {m['chatter_column']} chatters at t = {m['chatter_time']:.4g} s (its second "
                   f"differences at the step and at twice the step differ by {m['chatter']:.3g} of its range, "
                   f"tolerance {CHATTER_TOL:g})")
    return out
