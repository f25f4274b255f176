"""Independent high-accuracy reference of the book example (docs/examples.md, 'Book example').

Written from the fixed numbers of docs/examples.md, 'Book example' only (no ``ocp`` import), so it checks both
methods from outside:

- undamped (``book_linear.yaml``): closed forms
  ``F_c1 = m (Ÿ2 + g) − F_c2``, ``Y1 = Y2 − s1 + F_c1/c_p``, ``Y3 = Y2 + s3 + F_c2/c_k``;
- damped (``book_linear_damped.yaml``): the two first-order ODEs
  ``d_p (Ẏ1 − Ẏ2) = F_c1 − c_p (Y1 − Y2 + s1)``, ``d_k (Ẏ3 − Ẏ2) = F_c2 − c_k (Y3 − Y2 − s3)``
  from the static start, integrated phase by phase (Ẏ2 jumps at T_d) with scipy's Radau at
  rtol 1e-12, atol 1e-14, dense output.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

M, G = 25.0, 9.81
CP, CK, DP, DK = 20e3, 10e3, 500.0, 1000.0
S1 = S3 = 0.05
T_KS, T_D, T_END = 1.0, 2.0, 4.0
Y2S, Y2D, AY, TY = 0.200, 0.300, 0.02, 1.0
F0, FS, AF, TF = -20.0, -100.0, 10.0, 0.5
CF = np.log(FS / F0 - 1.0) / T_KS


def _sigma(tau, r=0):
    """Septic smoothstep 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ and its derivatives."""
    c = np.array([0, 0, 0, 0, 35.0, -84.0, 70.0, -20.0])
    p = np.polynomial.Polynomial(c).deriv(r)
    return p(tau)


def object_z(t, r=0, phase=None):
    """Y2 and its r-th derivative; ``phase`` (0, 1, 2) picks the side at a boundary."""
    t = np.asarray(t, float)
    ph = np.where(t <= T_KS, 0, np.where(t <= T_D, 1, 2)) if phase is None else np.full(t.shape, phase)
    w = 2 * np.pi / TY
    lift = (Y2S if r == 0 else 0.0) + (Y2D - Y2S) * _sigma((t - T_KS) / (T_D - T_KS), r) / (T_D - T_KS) ** r
    sine = AY * w**r * np.sin(w * (t - T_D) + r * np.pi / 2)
    motion = (Y2D if r == 0 else 0.0) + sine
    hold = np.full(t.shape, Y2S if r == 0 else 0.0)
    return np.where(ph == 0, hold, np.where(ph == 1, lift, motion))


def follower_force(t, phase=None):
    """F_c2 (N): eq. (268) while gripping, then Fs, then Fs + A_f sin(2π(t − T_d)/T_f)."""
    t = np.asarray(t, float)
    ph = np.where(t <= T_KS, 0, np.where(t <= T_D, 1, 2)) if phase is None else np.full(t.shape, phase)
    grip = F0 * (1.0 + np.exp(CF * t))
    motion = FS + AF * np.sin(2 * np.pi * (t - T_D) / TF)
    return np.where(ph == 0, grip, np.where(ph == 1, FS, motion))


def leader_force(t, phase=None):
    return M * (object_z(t, 2, phase) + G) - follower_force(t, phase)


def undamped(t):
    """Closed forms on the times ``t``: dict of Y1, Y3 (m), F1, F2 (N)."""
    F1, F2, Y2 = leader_force(t), follower_force(t), object_z(t)
    return {"Y1": Y2 - S1 + F1 / CP, "Y3": Y2 + S3 + F2 / CK, "F1": F1, "F2": F2}


def damped(t, rtol=1e-12, atol=1e-14):
    """Radau solution of the damped ODEs on the times ``t`` (sorted, within [0, 4])."""
    t = np.asarray(t, float)
    y = np.array([undamped([0.0])["Y1"][0], undamped([0.0])["Y3"][0]])  # static start, at rest
    edges = [(0.0, T_KS, 0), (T_KS, T_D, 1), (T_D, T_END, 2)]
    Y1, Y3 = np.full(t.shape, np.nan), np.full(t.shape, np.nan)
    for t0, t1, ph in edges:
        def rhs(s, x, ph=ph):
            Y2, dY2, ddY2, F2 = _scalar(s, ph)
            F1 = M * (ddY2 + G) - F2
            return [dY2 + (F1 - CP * (x[0] - Y2 + S1)) / DP, dY2 + (F2 - CK * (x[1] - Y2 - S3)) / DK]

        sol = solve_ivp(rhs, (t0, t1), y, method="Radau", rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"reference: Radau failed on [{t0}, {t1}]: {sol.message}")
        sel = (t >= t0) & (t <= t1)
        Y1[sel], Y3[sel] = sol.sol(t[sel])
        y = sol.y[:, -1]
    return {"Y1": Y1, "Y3": Y3, "F1": leader_force(t), "F2": follower_force(t)}


def _scalar(t: float, ph: int):
    """(Y2, Ẏ2, Ÿ2, F_c2) at one time in phase ``ph``: plain floats, for the ODE right-hand side."""
    if ph == 0:
        return Y2S, 0.0, 0.0, F0 * (1.0 + math.exp(CF * t))
    if ph == 1:
        h = T_D - T_KS
        u = (t - T_KS) / h
        s0 = u**4 * (35 + u * (-84 + u * (70 - 20 * u)))
        s1 = u**3 * (140 + u * (-420 + u * (420 - 140 * u)))
        s2 = u**2 * (420 + u * (-1680 + u * (2100 - 840 * u)))
        d = Y2D - Y2S
        return Y2S + d * s0, d * s1 / h, d * s2 / h**2, FS
    w = 2 * math.pi / TY
    a = w * (t - T_D)
    return Y2D + AY * math.sin(a), AY * w * math.cos(a), -AY * w * w * math.sin(a), \
        FS + AF * math.sin(2 * math.pi * (t - T_D) / TF)


def reference(damping: bool, t):
    return damped(t) if damping else undamped(t)


def errors(nom_t, y1, y3, f1, damping: bool) -> dict:
    """Max |error| of a nominal's arm1/arm2 positions (m) and the leader force (N) on its grid."""
    ref = reference(damping, nom_t)
    return {"pos": float(max(np.max(np.abs(y1 - ref["Y1"])), np.max(np.abs(y3 - ref["Y3"])))),
            "force": float(np.max(np.abs(f1 - ref["F1"])))}
