"""Load distribution, the whole-horizon QP's forces as smooth functions of time, and their end conditions.

A per-sample QP (:mod:`ocp.distribution.qp`) chooses each sample's forces alone.  Where a bound
binds, its active set switches from sample to sample, the forces kink there, and the C² spline
through them (:mod:`ocp.distribution.schedule`) turns the kinks into second derivatives of order
1/dt².  Those reach the nodes' accelerations through the connections' compliance and the joint
torques through the inertial term: the nominal chatters.

The whole-horizon QP of :mod:`ocp.distribution.horizon` therefore does not choose the samples'
forces freely.  Per follower coordinate it chooses the deviation from the squeeze as a cubic
B-spline on knots a smoothing time L apart (:func:`smoothing_time`)::

    x_k = x*_k + Σ_j B_j(t_k) c_j,

with x*_k the per-sample optimum without bounds (Q_kᵀ ŵ_f: the end-of-gripping squeeze carried
along with the object) and c_j the QP's unknowns.  The deviation is C² by construction (its third
derivative jumps at the knots only), so where a bound engages or releases the forces bend over
L, not over one sample, and τ, q̈ and Ÿ stay continuous; where no bound is active, c = 0 is the
optimum, so the unconstrained solution is not moved at all.  The bounds (squeeze, linearized
torques) are still rows at every sample.  The knots do not depend on the output grid (unless it
is coarser than ``MIN_STEPS`` steps per knot), so neither do the forces.  A B-spline basis is
used rather than a penalty on the samples' third differences: the penalty's weight grows as
(L/dt)⁶ against the objective's, which on a fine grid leaves the QP too ill-conditioned for its
tolerances (measured: 10⁸ at dt 0.004).

End conditions, where the object's prescribed motion is at rest (its rates and accelerations
zero to 1e-9 of their largest in the phase):

- at the start, the first three B-splines are left out: the deviation and its first two
  derivatives are zero at t0, so the forces leave the end of gripping (whose forces x*_0 are)
  with the coordinated forces' value, rate and curvature;
- at the end, the last three B-splines enter as their sum (one unknown): the deviation's first
  two derivatives are zero at t1 while its value is free, and x* is stationary there (the object
  at rest), so the forces are stationary at the end; the schedule's spline is clamped there (zero
  rate at t1, :func:`ocp.distribution.schedule.follower_forces`), so that the contact nodes, and
  the arms holding them, come to rest with the object (a massless node's rate is its
  connection's compliance times the force rate once the object is at rest).

The alternative, forces equal to the static distribution at the final pose, would fix the
torques at the end; where a limit binds there (the pan-limited showcase's does) it need not be
feasible, while stationary forces are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline

__all__ = ["FRACTION", "MIN_STEPS", "TimeBasis", "at_rest", "smoothing_time", "time_basis"]

FRACTION = 1.0 / 30.0  # the knot spacing L as a fraction of the phase's duration ...
MIN_STEPS = 4.0        # ... and at least this many sample steps
DEGREE = 5             # quintic B-splines: the forces C⁴, their second derivative (Ÿ, q̈, τ) C²
REST = 1e-9            # rates below this fraction of their largest in the phase count as rest


def smoothing_time(duration: float, h: float) -> float:
    """L (s): ``FRACTION`` of the phase's ``duration``, at least ``MIN_STEPS`` steps ``h``."""
    return max(FRACTION * duration, MIN_STEPS * h)


def at_rest(dY: np.ndarray, ddY: np.ndarray) -> tuple[bool, bool]:
    """Whether the object is at rest at the first and at the last of its samples (N, n)."""
    scale = max(float(np.abs(dY).max()), float(np.abs(ddY).max()), 1e-300)
    still = lambda k: max(float(np.abs(dY[k]).max()), float(np.abs(ddY[k]).max())) <= REST * scale
    return still(0), still(-1)


@dataclass(frozen=True)
class TimeBasis:
    """x = ``free`` + ``K`` c over the stacked samples x (N·nx), c the QP's unknowns.

    Attributes
    ----------
    K : scipy.sparse.csc_matrix, shape (N·nx, M·nx)
        The B-splines at the samples, one block per coordinate of x.
    free : numpy.ndarray, shape (N·nx,)
        x*, the per-sample optimum without bounds, stacked.
    length : float
        The knot spacing L, s.
    rest : (bool, bool)
        Whether the start and the end conditions hold (the object at rest there).
    """

    K: sp.csc_matrix
    free: np.ndarray
    length: float
    rest: tuple[bool, bool]

    def forces(self, c: np.ndarray) -> np.ndarray:
        """x (N·nx) of the unknowns ``c``."""
        return self.free + self.K @ c

    def record(self) -> dict:
        """What summary.json records of it."""
        return {"smoothing": "quintic B-spline deviation from the squeeze", "smoothing_time": self.length,
                "start": "coordinated forces to second order (first three B-splines left out)" if self.rest[0]
                else "free",
                "end": ("rest: follower force rate and its change zero (last three B-splines summed), "
                        "spline clamped to zero rate") if self.rest[1] else "free"}


def time_basis(t: np.ndarray, free: np.ndarray, rest: tuple[bool, bool]) -> TimeBasis:
    """The B-spline basis and end conditions (module docstring) of one phase.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        The phase's samples, s.
    free : numpy.ndarray, shape (N, nx)
        x*_k, the per-sample optimum without bounds.
    rest : (bool, bool)
        Whether the object is at rest at the start and at the end (:func:`at_rest`).
    """
    nx = free.shape[1]
    T = float(t[-1] - t[0])
    L = smoothing_time(T, float(np.median(np.diff(t))))
    pieces = max(4, round(T / L))
    knots = np.r_[[t[0]] * DEGREE, np.linspace(t[0], t[-1], pieces + 1), [t[-1]] * DEGREE]
    B = sp.csc_matrix(BSpline.design_matrix(np.clip(t, t[0], t[-1]), knots, DEGREE))  # (N, pieces + DEGREE)
    keep = np.eye(B.shape[1])  # columns: the B-splines the QP's unknowns multiply
    if rest[1]:
        keep = np.column_stack([keep[:, :-3], keep[:, -3:].sum(axis=1)])
    if rest[0]:
        keep = keep[:, 3:]
    B = (B @ sp.csc_matrix(keep)).tocsc()
    return TimeBasis(sp.kron(B, sp.eye(nx), format="csc"), free.ravel(), T / pieces, tuple(rest))
