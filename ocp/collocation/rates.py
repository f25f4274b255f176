"""The unknowns' rates on the output grid taken from the model's rows, not the polynomials.

A collocation polynomial is most accurate in its values; each time derivative loses about one
order (the first sample of a phase, an interval start, is worst of all).  Where a rate is itself
an unknown of Newton's law — the velocity of a massless node whose damping enters an equation
row (order 1), the acceleration of a node with inertia (order 2) — the row gives it exactly from
the accurate values: Newton's law is affine in those rates (inertia, damping), so one linear
solve per sample makes every equation row hold, and the leader's force, its own row, follows
from accurate values only.  The acceleration of an order-1 node is then the time derivative of
that row-given velocity (a central difference over ±1e-5 s on the sample's own interval
polynomial and phase signals, both analytic across the phase's ends), which differentiates the
polynomial once instead of twice.  Algebraic unknowns (order 0) keep their polynomial's rates.
"""
from __future__ import annotations

import copy

import numpy as np

from .result import Trajectories

__all__ = ["rates_from_rows", "output_trajectories"]

STEP = 1e-5  # s: the central difference of the row-given velocities (truncation ~2e-11·d³v/dt³, round-off ~1e-11·v)


def _targets(dae) -> list[tuple[str, int]]:
    L = dae.L
    return [("dY", int(c)) for c in L.y_index[L.order == 1]] + [("ddY", int(c)) for c in L.y_index[L.order == 2]]


def _jacobian(dae, traj: Trajectories, targets) -> np.ndarray:
    """d(equation rows)/d(rates) per sample, (M, rows, k): a finite difference of the task's numeric
    residual, exact up to round-off for the affine dependence inertia and damping give."""
    rows = dae.L.eq_rows
    r0 = traj.R[:, rows]
    probe = copy.copy(traj)
    J = np.empty(r0.shape + (len(targets),))
    for k, (kind, c) in enumerate(targets):
        arr = getattr(traj, kind).copy()
        step = 1e-3 * max(1.0, float(np.max(np.abs(arr[:, c]))))
        arr[:, c] += step
        setattr(probe, kind, arr)
        probe.close()
        J[:, :, k] = (probe.R[:, rows] - r0) / step
        setattr(probe, kind, getattr(traj, kind))
    return J


def rates_from_rows(dae, traj: Trajectories, J: np.ndarray | None = None, close: bool = True):
    """``(copy of traj, J)``: the copy's order-1 velocities and order-2 accelerations solve the
    equation rows sample by sample (least squares where rows outnumber those rates), with the
    rows' Jacobian ``J`` with respect to those rates (computed here unless given; one linear
    solve is exact for an affine dependence).  ``close``: recompute the copy's forces and residual.
    """
    targets = _targets(dae)
    if not targets:
        return traj, None
    J = _jacobian(dae, traj, targets) if J is None else J
    dz = _batched_lstsq(J, traj.R[:, dae.L.eq_rows])
    out = copy.copy(traj)
    out.dY, out.ddY = traj.dY.copy(), traj.ddY.copy()
    for k, (kind, c) in enumerate(targets):
        getattr(out, kind)[:, c] += dz[:, k]
    if close:
        out.close()
    return out, J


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
    cols = dae.L.y_index[dae.L.order == 1]
    if not cols.size:
        return rates_from_rows(dae, Trajectories(dae, tr, w, t, interval=i, tau=tau))[0]
    # one evaluation at t, t - STEP, t + STEP, each on the sample's own interval polynomial
    k = np.repeat([0.0, -1.0, 1.0], t.size)
    ii = np.tile(i, 3)
    rows, _ = rates_from_rows(dae, Trajectories(dae, tr, w, np.tile(t, 3) + k * STEP, interval=ii,
                                                tau=np.tile(tau, 3) + k * STEP / tr.h[ii]), close=False)
    M = t.size
    out = rows.take(slice(0, M))
    out.ddY = out.ddY.copy()
    out.ddY[:, cols] = (rows.dY[2 * M:, cols] - rows.dY[M:2 * M, cols]) / (2 * STEP)
    out.close()
    return out
