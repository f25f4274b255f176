"""Rotations and node-pose conventions, symbolic (CasADi) and numeric.

Conventions (the whole project uses them):

- ``planar``: a node pose is (x, z, θ); θ is the rotation about +y, right-handed, so
  ``R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]`` maps body (x, z) to world (x, z).  Angles add
  exactly.
- ``spatial``: a node pose is (x, y, z, a) with ``a`` the **rotation vector** (axis·angle,
  ``R = exp([a]×)``), world frame.  Orientation velocities are world angular velocities ω, not
  rotation-vector rates; ``ω = J_l(a) ȧ`` with the left Jacobian of SO(3).
- The generalized force that an orientation coordinate carries is always reported as the
  **world moment** (the dual of ω), never the dual of ȧ.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

_SMALL = 1e-16  # below this |a|², the Taylor branches are exact to machine precision


def skew(w):
    """[w]× for a 3-vector (CasADi or numpy)."""
    if isinstance(w, np.ndarray):
        return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0)
    )


def vee(S):
    """Inverse of :func:`skew` applied to the skew part of ``S``."""
    if isinstance(S, np.ndarray):
        return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])
    return 0.5 * ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


def _coeffs(th2):
    """sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³ as CasADi expressions safe at θ = 0."""
    big = ca.if_else(th2 < _SMALL, 1.0, th2)
    th = ca.sqrt(big)
    a = ca.if_else(th2 < _SMALL, 1 - th2 / 6, ca.sin(th) / th)
    b = ca.if_else(th2 < _SMALL, 0.5 - th2 / 24, (1 - ca.cos(th)) / big)
    c = ca.if_else(th2 < _SMALL, 1.0 / 6 - th2 / 120, (th - ca.sin(th)) / (big * th))
    return a, b, c


def rotvec_to_matrix(a):
    """exp([a]×) (Rodrigues), symbolic.  Exact at and away from identity."""
    th2 = ca.dot(a, a)
    sa, cb, _ = _coeffs(th2)
    A = skew(a)
    return ca.DM.eye(3) + sa * A + cb * (A @ A)


_SERIES = 1.0  # |a|² below which left_jacobian takes its coefficients from their series
_TERMS = 10  # terms of those series: the next one is below 1/23! (4e-23) of the first


def _series(th2, first: int):
    """Σ_k (−θ²)^k / (2k + first)!, k < _TERMS, by Horner's rule (an expression of θ² alone)."""
    from math import factorial

    out = 0.0
    for k in reversed(range(_TERMS)):
        out = out * (-th2) + 1.0 / factorial(2 * k + first)
    return out


def left_jacobian(a):
    """J_l(a) with ω = J_l(a) ȧ for R = exp([a]×) (world angular velocity).

    J_l = I + b [a]× + c [a]×², b = (1 − cos θ)/θ², c = (θ − sin θ)/θ³.  Near the identity both
    quotients cancel (c loses all digits by θ ≈ 1e-5 rad, and its derivatives, which twist rates
    and their sensitivities take, earlier still), so below θ² = 1 they are their Taylor series in
    θ² (smooth, exact to rounding, derivatives included); above, b = 2 sin²(θ/2)/θ² (no
    cancellation) and c as written, which loses under 1e-15 there.
    """
    th2 = ca.dot(a, a)
    big = ca.if_else(th2 < _SERIES, 1.0, th2)
    th = ca.sqrt(big)
    b = ca.if_else(th2 < _SERIES, _series(th2, 2), 2 * ca.sin(th / 2) ** 2 / big)
    c = ca.if_else(th2 < _SERIES, _series(th2, 3), (th - ca.sin(th)) / (big * th))
    A = skew(a)
    return ca.DM.eye(3) + b * A + c * (A @ A)


def matrix_to_rotvec(R):
    """log(R) as a rotation vector, symbolic, for rotation angles in [0, π).

    Uses θ = atan2(|w|, (tr R − 1)/2) with w = vee(R − Rᵀ)/2 = sin θ · axis, so it stays smooth at
    identity (the deformations it measures are small) and accurate up to π − 1e-6 rad (to about
    1e-16 / sin θ of the axis).

    Within about 1e-8 rad of a half-turn (|w|² below 1e-16) the identity branch is taken, and the
    result is ≈ w, almost the zero vector, not θ · axis; at θ = π it is exactly zero.  This is
    kept: the rotation vector is discontinuous at π (π u and −π u are one rotation), so no smooth
    expression is right there, and the expression the models are built from must not change
    (their nominals would).  The poses and deformations it measures stay far from a half-turn;
    :func:`np_matrix_to_rotvec` is right at and near π.
    """
    w = vee(R)
    s2 = ca.dot(w, w)
    c = (R[0, 0] + R[1, 1] + R[2, 2] - 1) / 2
    s = ca.sqrt(ca.if_else(s2 < _SMALL, 1.0, s2))
    factor = ca.if_else(s2 < _SMALL, 1 + s2 / 6, ca.atan2(s, c) / s)
    return factor * w


def planar_matrix(theta):
    """R(θ) acting on (x, z), rotation about +y."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))


# ---------------------------------------------------------------- numeric twins (numpy)

def np_rotvec_to_matrix(a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    th = np.linalg.norm(a)
    A = skew(a)
    if th < 1e-8:
        return np.eye(3) + A + 0.5 * A @ A
    return np.eye(3) + np.sin(th) / th * A + (1 - np.cos(th)) / th**2 * (A @ A)


def np_matrix_to_rotvec(R) -> np.ndarray:
    """log(R) as a rotation vector θ u, θ in [0, π], numeric; right at and near a half-turn.

    Away from a half-turn, θ = atan2(|w|, (tr R − 1)/2) with w = vee(R − Rᵀ)/2 = sin θ u (the
    twin of :func:`matrix_to_rotvec`).  Within 1e-3 of π, where w carries too few digits of the
    axis (none at π), the axis comes from the symmetric part instead:
    ``(R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ``, its largest column normalized, signed along w.
    At θ = π exactly both signs are the same rotation; the one of that column is returned.
    """
    R = np.asarray(R, dtype=float)
    w = vee(R)
    s = np.linalg.norm(w)
    c = (np.trace(R) - 1) / 2
    if c < 0 and s < 1e-3:  # near a half-turn: the axis from the symmetric part
        B = 0.5 * (R + R.T) - c * np.eye(3)
        u = B[:, int(np.argmax(np.diag(B)))]
        u = u / np.linalg.norm(u)
        if w @ u < 0:
            u = -u
        return np.arctan2(s, c) * u
    if s < 1e-8:
        return w * (1 + s**2 / 6)
    return np.arctan2(s, c) / s * w


def np_planar_matrix(theta) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


def np_rpy_to_matrix(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def np_left_jacobian(a) -> np.ndarray:
    """Numeric twin of :func:`left_jacobian`: ω = J_l(a) ȧ, accurate at every angle.

    (1 − cos θ)/θ² is taken as 2 sin²(θ/2)/θ² (no cancellation); (θ − sin θ)/θ³ by its Taylor
    series below θ² = 0.1, where the next term is under 2e-15 of it.
    """
    a = np.asarray(a, dtype=float)
    th2 = float(a @ a)
    th = np.sqrt(th2)
    A = skew(a)
    b = 0.5 if th2 == 0 else 2 * np.sin(th / 2) ** 2 / th2
    if th2 < 0.1:
        c = 1 / 6 - th2 / 120 + th2**2 / 5040 - th2**3 / 362880 + th2**4 / 39916800
    else:
        c = (th - np.sin(th)) / (th2 * th)
    return np.eye(3) + b * A + c * (A @ A)
