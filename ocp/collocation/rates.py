"""The unknowns' rates on the output grid taken from the model's rows, not the polynomials.

A collocation polynomial is most accurate in its values; each time derivative loses about one
order (the first sample of a phase, an interval start, is worst of all).  Where a rate is itself
an unknown of Newton's law — the velocity of a massless node whose damping enters an equation
row (order 1), the acceleration of a node with inertia (order 2) — the row gives it exactly from
the accurate values: Newton's law is affine in those rates (inertia, damping), so one linear
solve per sample makes every equation row hold, and the leader's force, its own row, follows
from accurate values only.  The acceleration of an order-1 node is then the time derivative of
that row-given velocity (a second-order finite difference over 1e-5 s, inside the sample's
phase), which differentiates the polynomial once instead of twice.  Algebraic unknowns (order
0) keep their polynomial's rates.
"""
from __future__ import annotations

import copy

import numpy as np

from .result import Trajectories

__all__ = ["rates_from_rows", "output_trajectories"]

STEP = 1e-5  # s: the finite difference of the row-given velocities (truncation ~1e-10·d³v/dt³, round-off ~1e-11 v)


def _residual(traj: Trajectories, eq_rows: np.ndarray) -> np.ndarray:
    traj.close()
    return traj.R[:, eq_rows]


def rates_from_rows(dae, traj: Trajectories, sweeps: int = 2) -> Trajectories:
    """A copy of ``traj`` whose order-1 velocities and order-2 accelerations solve the equation
    rows sample by sample (least squares where rows outnumber those rates; ``sweeps`` linear
    solves, the second removing what the first left of any nonlinearity).

    The Jacobian of the rows with respect to the rates is a finite difference of the task's
    numeric residual: exact up to round-off for an affine dependence, which is what inertia
    and damping give.
    """
    L = dae.L
    yi, order = L.y_index, L.order
    targets = [("dY", int(c)) for c in yi[order == 1]] + [("ddY", int(c)) for c in yi[order == 2]]
    if not targets:
        return traj
    out = copy.copy(traj)
    out.dY, out.ddY = traj.dY.copy(), traj.ddY.copy()
    rows = L.eq_rows
    for _ in range(sweeps):
        r0 = _residual(out, rows)
        J = np.empty(r0.shape + (len(targets),))
        for k, (kind, c) in enumerate(targets):
            arr = getattr(out, kind)
            step = 1e-3 * max(1.0, float(np.max(np.abs(arr[:, c]))))
            arr[:, c] += step
            J[:, :, k] = (_residual(out, rows) - r0) / step
            arr[:, c] -= step
        # per sample: the least-squares rates (square and nonsingular where every unknown rate has its row)
        dz = _batched_lstsq(J, r0)
        for k, (kind, c) in enumerate(targets):
            getattr(out, kind)[:, c] += dz[:, k]
    out.close()
    return out


def _batched_lstsq(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``argmin |J_s x + r_s|`` for every sample s (J: (M, rows, k), r: (M, rows))."""
    u, sv, vt = np.linalg.svd(J, full_matrices=False)
    tol = sv[:, :1] * max(J.shape[1:]) * np.finfo(float).eps
    inv = np.where(sv > tol, 1.0 / np.where(sv > tol, sv, 1.0), 0.0)
    return -np.einsum("mkj,mj,mij,mi->mk", vt.transpose(0, 2, 1), inv, u, r)


def output_trajectories(dae, tr, w: np.ndarray, t: np.ndarray) -> Trajectories:
    """The trajectories of the solution ``w`` at the times ``t`` (s) with the unknowns' rates
    from the rows (:func:`rates_from_rows`) and order-1 accelerations differentiated from them."""
    t = np.asarray(t, float)
    i = tr.interval_of(t)
    tau = (t - tr.t_mesh[i]) / tr.h[i]
    out = rates_from_rows(dae, Trajectories(dae, tr, w, t, interval=i, tau=tau))
    cols = dae.L.y_index[dae.L.order == 1]
    if not cols.size:
        return out
    t0 = np.array([ph.t0 for ph in tr.problem.phases])[tr.phase_of[i]]
    t1 = np.array([ph.t1 for ph in tr.problem.phases])[tr.phase_of[i]]
    v = {}
    for k in (-2, -1, 1, 2):
        tk = t + k * STEP
        v[k] = rates_from_rows(dae, Trajectories(dae, tr, w, tk, interval=i, tau=tau + k * STEP / tr.h[i])).dY[:, cols]
    f0 = out.dY[:, cols]
    central = (v[1] - v[-1]) / (2 * STEP)
    forward = (-3 * f0 + 4 * v[1] - v[2]) / (2 * STEP)
    backward = (3 * f0 - 4 * v[-1] + v[-2]) / (2 * STEP)
    a = np.where((t - 2 * STEP < t0)[:, None], forward, np.where((t + 2 * STEP > t1)[:, None], backward, central))
    out.ddY[:, cols] = a
    out.close()
    return out
