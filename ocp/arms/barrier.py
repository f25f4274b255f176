"""The position limits of an arm as a smooth barrier inside a margin of each finite limit.

:class:`_Margin` is the barrier of :func:`ocp.arms.ik_qp.inverse_kinematics_qp`'s posture problem
(its derivatives, the fraction-to-the-boundary step bounds, the interior); :func:`within_margins`
tells where that IK and the posture-nearest one of :mod:`ocp.arms.ik` part.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocp.arms.model import Arm

__all__ = ["BIG", "MARGIN", "within_margins"]

BIG = 1e20  # proxsuite's convention for an absent bound
MARGIN = 0.05  # default width of the position limits' barrier zone, a fraction of the range


@dataclass(frozen=True)
class _Margin:
    """The position limits as a smooth barrier inside a margin of each finite limit.

    ``beta(q) = w sum_j phi(u_j)``, ``u_j`` the distance of q_j to its nearer limit in units of
    the margin ``delta_j`` and ``phi(u) = (1 - u)^4 / u`` for u < 1 (0 beyond): zero with its
    first three derivatives where a joint enters the margin, infinite at the limit.  The
    posture problem's minimizer is then a C2 function of the task (q, dq and ddq continuous in
    time), so a joint slows down before its limit instead of stopping on it with a jump of its
    rate (a hard bound that switches on).
    ``w = delta^2`` gives the barrier the posture term's units (rad^2 or m^2).
    """

    lower: np.ndarray   # (nq,) limits, +-BIG where not given
    upper: np.ndarray
    delta: np.ndarray   # (nq,) margins (rad or m), 0 where a joint has no finite range

    @classmethod
    def of(cls, arm: Arm, fraction: float) -> "_Margin":
        lo, hi = arm.position_lower, arm.position_upper
        finite = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        delta = np.where(finite, fraction * np.where(finite, hi - lo, 0.0), 0.0)
        return cls(np.where(finite, lo, -BIG), np.where(finite, hi, BIG), delta)

    def _sides(self, q):
        """Per joint: u (distance / margin), and the sign s of du/dq (lower side +1, upper -1)."""
        on = self.delta > 0
        d = np.where(on, self.delta, 1.0)
        lo_side = (q - self.lower) <= (self.upper - q)
        u = np.where(lo_side, (q - self.lower) / d, (self.upper - q) / d)
        return np.where(on & (u < 1.0), u, 1.0), np.where(lo_side, 1.0, -1.0) / d

    def derivatives(self, q):
        """(d beta/dq, d2 beta/dq2, d3 beta/dq3), each (nq,): the barrier is separable."""
        u, s = self._sides(q)
        w = self.delta ** 2
        a = 1.0 - u
        d1 = -4 * a ** 3 / u - a ** 4 / u ** 2
        d2 = 12 * a ** 2 / u + 8 * a ** 3 / u ** 2 + 2 * a ** 4 / u ** 3
        d3 = -24 * a / u - 36 * a ** 2 / u ** 2 - 24 * a ** 3 / u ** 3 - 6 * a ** 4 / u ** 4
        return w * d1 * s, w * d2 * s ** 2, w * d3 * s ** 3

    def interior(self, q):
        """q moved strictly inside the limits (a barrier is not defined on them)."""
        eps = 1e-9 * np.maximum(self.delta, 1e-300)
        return np.where(self.delta > 0, np.clip(q, self.lower + eps, self.upper - eps), q)

    def step_bounds(self, q):
        """Fraction-to-the-boundary step bounds: a Newton step keeps 1 % of the distance."""
        on = self.delta > 0
        return (np.where(on, -0.99 * (q - self.lower), -BIG), np.where(on, 0.99 * (self.upper - q), BIG))

    def inside(self, q) -> bool:
        """Whether no joint of q (N, nq) enters its margin."""
        u, _ = self._sides(np.atleast_2d(q))
        return bool(np.all(u >= 1.0))


def within_margins(arm: Arm, q, margin: float = MARGIN) -> bool:
    """Whether no joint of ``q`` (N, nq; rad or m) enters the barrier zone of its position
    limits (``margin``, a fraction of the range), where :func:`inverse_kinematics_qp` and the
    posture-nearest inverse kinematics of :mod:`ocp.arms` part."""
    return _Margin.of(arm, margin).inside(q)
