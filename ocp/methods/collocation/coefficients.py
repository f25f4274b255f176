"""Collocation coefficients, apart from any transcription.

On the unit interval τ ∈ [0, 1] the state polynomial interpolates the interval's start (τ_0 = 0)
and the ``d`` collocation points τ_1..τ_d (``casadi.collocation_points``: Radau IIA ends at
τ_d = 1, Gauss–Legendre does not).  Everything here is plain numpy.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

MAX_DERIVATIVE = 3


@dataclass(frozen=True)
class Coefficients:
    """Lagrange basis on ``tau = (0, τ_1, ..., τ_d)`` and its quadrature.

    Attributes
    ----------
    tau : (d+1,) nodes; ``tau[1:]`` are the collocation points.
    end : (d+1,) ``l_j(1)``: the polynomial's value at the interval end (continuity).
    weights : (d,) quadrature weights on the collocation points (∫_0^1 of their own basis).
    """

    scheme: str
    degree: int

    @cached_property
    def tau(self) -> np.ndarray:
        return np.r_[0.0, ca.collocation_points(self.degree, self.scheme)]

    @cached_property
    def _basis(self) -> list[np.poly1d]:
        out = []
        for j in range(self.degree + 1):
            p = np.poly1d([1.0])
            for r in range(self.degree + 1):
                if r != j:
                    p *= np.poly1d([1.0, -self.tau[r]]) / (self.tau[j] - self.tau[r])
            out.append(p)
        return out

    def basis(self, s, order: int = 0) -> np.ndarray:
        """``B[i, j] = l_j^(order)(s_i)`` (per unit τ), shape (len(s), d+1)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.column_stack([np.polyder(p, order)(s) if order else p(s) for p in self._basis])

    @cached_property
    def end(self) -> np.ndarray:
        return self.basis([1.0])[0]

    @cached_property
    def derivative(self) -> list[np.ndarray]:
        """``derivative[r][j, i] = l_i^(r)(τ_j)`` at the collocation points j = 1..d (r = 0..3)."""
        return [self.basis(self.tau[1:], r) for r in range(MAX_DERIVATIVE + 1)]

    @cached_property
    def weights(self) -> np.ndarray:
        pts = self.tau[1:]
        w = []
        for j in range(self.degree):
            p = np.poly1d([1.0])
            for r in range(self.degree):
                if r != j:
                    p *= np.poly1d([1.0, -pts[r]]) / (pts[j] - pts[r])
            P = np.polyint(p)
            w.append(P(1.0) - P(0.0))
        return np.asarray(w)

    @property
    def includes_end(self) -> bool:
        return abs(self.tau[-1] - 1.0) < 1e-14
