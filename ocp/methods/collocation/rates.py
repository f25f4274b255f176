"""The unknowns' rates on the output grid from the model's rows, not from the polynomials' derivatives.

A collocation polynomial is most accurate in its values; each time derivative loses about one
order (the first sample of a phase, an interval start, is worst of all).  The output therefore
takes from the polynomials only the states — the positions of nodes of order 2 and 1 and the
velocities of order 2 — and, with the phase's signals and their exact time derivatives, treats
Newton's law of the equation nodes as the semi-explicit DAE it is:

    x = (Y₂, V₂, Y₁)                 states: the polynomials' values
    z = (Y₀, dY₁, ddY₂)              g(x, z, s(t)) = 0: the equation rows (square, index one)
    ẋ = (V₂, ddY₂, dY₁)

``z`` solves the rows (one Newton step from the polynomials' values: exact where the rows are
affine in ``z``, quadratically close otherwise); its rates follow by implicit differentiation
along the solution, ``g_z ż = −(g_x ẋ + g_s ṡ)`` and ``g_z z̈ = −(D²g[w, w] + g_x ẍ + g_s s̈)``
with ``w = (ẋ, ṡ, ż)``.  So algebraic unknowns (order 0: massless and undamped) get velocities
and accelerations from accurate values, order-1 nodes their accelerations, and every equation
row holds at every sample; the leader's force, its own row, follows.  Free follower forces and
the C block are polynomials of their own: they enter with their polynomials' rates.

The whole map from (polynomial values and rates, signal jet, ``theta``) to the node arrays is one
CasADi Function per phase (:func:`rates_function`), so its derivatives — the sensitivities
(:mod:`.sensitivity`) — are those of the very map the nominal applies.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.core.maps import evaluate
from ocp.methods.collocation import signals
from ocp.methods.collocation.result import Trajectories

__all__ = ["rates_function", "signal_jet", "signal_jet_jacobian", "output_trajectories", "phase_samples"]


def _jet_function(dae, i: int) -> ca.Function:
    """``jet(t, theta) -> (s, ṡ, s̈, ∂(s, ṡ, s̈)/∂theta)`` of phase ``i``'s signal vector (:meth:`ElasticDAE.signals_on`)."""
    def make():
        t, th = ca.SX.sym("t"), dae.th
        if dae.theta is not None:
            s = dae.signal_function(i)(t, th)[0]
        else:
            Ps = ca.DM(np.asarray(dae.task.phases[i].reference, float))
            s = ca.vertcat(*signals.rows(dae, i, lambda sig, r: sig.symbolic(t, r), Ps))
        s1 = ca.jacobian(s, t)
        s2 = ca.jacobian(s1, t)
        jet = ca.vertcat(s, s1, s2)
        return ca.Function(f"jet_{i}", [t, th], [jet, ca.densify(ca.jacobian(jet, th))], ["t", "theta"],
                           ["jet", "djet"])

    return caches.kept_on(dae, "jet_functions", i, make)


def signal_jet(dae, i: int, t, theta=None) -> np.ndarray:
    """Phase ``i``'s signals and their first two time derivatives at times ``t`` (s): (3, n_signals, len(t))."""
    t = np.atleast_1d(np.asarray(t, float))
    theta = dae.theta_values if theta is None else np.asarray(theta, float)
    jet = evaluate(_jet_function(dae, i), t.size, t[None, :], theta)[0]
    return jet.reshape(3, dae.n_signals(i), t.size)


def signal_jet_jacobian(dae, i: int, t) -> np.ndarray:
    """∂(signal jet)/∂theta of phase ``i`` at times ``t``: (3, n_signals, len(t), len(theta))."""
    t = np.atleast_1d(np.asarray(t, float))
    k = dae.theta_values.size
    d = evaluate(_jet_function(dae, i), t.size, t[None, :], dae.theta_values)[1]  # (3 n_s, M·k)
    return d.reshape(3, dae.n_signals(i), t.size, k)


def rates_function(dae, i: int) -> ca.Function:
    """``rates(p, dp, ddp, s, ds, dds, theta) -> (Y, dY, ddY, Fs, nu, dnu, Fc)`` of phase ``i`` at one point.

    ``p, dp, ddp``: the polynomials' values and first two rates there; ``s, ds, dds``: the phase's
    signal vector and its time derivatives.  Outputs: the stacked poses and generalized rates of
    every node (the unknowns' rates from the rows, module docstring), the followers' world
    wrenches, the twists, twist rates and contact forces (the leader's from its own row).
    """
    return caches.kept_on(dae, "rate_functions", i, lambda: _make_rates(dae, i))


def _make_rates(dae, i: int) -> ca.Function:
    L, m, task = dae.L, dae.model, dae.task
    n_p, n_s = L.n_p, dae.n_signals(i)
    p, dp, ddp = (ca.SX.sym(nm, n_p) for nm in ("p", "dp", "ddp"))
    s, ds, dds = (ca.SX.sym(nm, n_s) for nm in ("s", "ds", "dds"))
    theta = dae.th
    order = L.order
    i0, i1, i2 = (np.flatnonzero(order == k) for k in range(3))
    yi = L.y_index
    sY = np.arange(L.sY.start, L.sY.stop)
    z = ca.SX.sym("z", L.n_u)  # (Y₀, dY₁, ddY₂) in the order of the unknowns' coordinates
    n0, n1 = i0.size, i1.size
    z0, z1, z2 = z[:n0], z[n0:n0 + n1], z[n0 + n1:]
    pres = m.slice(L.prescribed)
    sig = dae._signals(i, s)

    def nodes(zz):
        Y, dY, ddY = (ca.SX.zeros(m.size) for _ in range(3))
        a0, a1, a2 = zz[:n0], zz[n0:n0 + n1], zz[n0 + n1:]
        for idx, val in ((i0, a0), (i1, p[sY[i1].tolist()]), (i2, p[sY[i2].tolist()])):
            if idx.size:
                Y[yi[idx].tolist()] = val
        if i1.size:
            dY[yi[i1].tolist()] = a1
        if i2.size:
            dY[yi[i2].tolist()] = p[L.sV]
            ddY[yi[i2].tolist()] = a2
        Y[pres], dY[pres], ddY[pres] = sig["P"], sig["dP"], sig["ddP"]
        return Y, dY, ddY

    pins = task.rows_of[i]
    level = dict(zip(yi.tolist(), order.tolist()))

    def rows(zz):
        Y, dY, ddY = nodes(zz)
        E = None
        if pins.pinned:  # a pin at its coordinate's differential order: the row the rates solve for
            X = [dae.targets(i, v, k) for k, v in enumerate((s, ds, dds))]
            E = ca.SX.zeros(m.size)
            for gi in pins.pinned:
                E[gi] = (Y, dY, ddY)[level[gi]][gi] - X[level[gi]][gi]
        return dae.newton_rows(i, s, Y, dY, ddY, dae.follower_forces(i, s, Y, p), E)[1]

    g = rows(z)
    # the states' rates: Y₂ -> V₂, V₂ -> ddY₂, Y₁ -> dY₁; the other polynomials (free forces, the C
    # block, joints) move with their own rates; the algebraic Y₀ polynomial does not enter g
    rate = ca.SX(dp)
    extra = np.ones(n_p, bool)
    extra[L.sY], extra[L.sV] = False, False
    if i2.size:
        rate[sY[i2].tolist()] = p[L.sV]
        rate[L.sV] = z2
    if i1.size:
        rate[sY[i1].tolist()] = z1
    if i0.size:
        rate[sY[i0].tolist()] = 0
    zd = ca.SX.sym("zd", L.n_u)
    S = ca.vertcat(p, s, z)
    gz = ca.jacobian(g, z)
    rhs1 = ca.jtimes(g, S, ca.vertcat(rate, ds, ca.DM.zeros(L.n_u)))
    w = ca.vertcat(rate, ds, zd)
    ddp_extra = ddp * ca.DM(extra.astype(float))
    rhs2 = ca.jtimes(ca.jtimes(g, S, w), S, w) + ca.jtimes(g, S, ca.vertcat(ddp_extra, dds, ca.DM.zeros(L.n_u)))
    terms = ca.Function("terms", [p, dp, ddp, s, ds, dds, theta, z, zd], [g, gz, rhs1, rhs2])
    # one Newton step from the polynomials' values, then the rates at that point
    guess = ca.vertcat(p[sY[i0].tolist()] if n0 else ca.SX(0, 1), dp[sY[i1].tolist()] if n1 else ca.SX(0, 1),
                       dp[L.sV] if i2.size else ca.SX(0, 1))
    args = [p, dp, ddp, s, ds, dds, theta]
    g0, gz0, _, _ = terms(*args, guess, ca.SX.zeros(L.n_u))
    zs = guess - ca.solve(gz0, g0)
    _, gzs, r1, _ = terms(*args, zs, ca.SX.zeros(L.n_u))
    zds = -ca.solve(gzs, r1)
    zdds = -ca.solve(gzs, terms(*args, zs, zds)[3])
    Y, dY, ddY = nodes(zs)
    if n0:  # the algebraic unknowns' rates
        dY[yi[i0].tolist()] = zds[:n0]
        ddY[yi[i0].tolist()] = zdds[:n0]
    if n1:
        ddY[yi[i1].tolist()] = zds[n0:n0 + n1]
    R, _, Fs = dae.newton_rows(i, s, Y, dY, ddY, dae.follower_forces(i, s, Y, p))
    Fc = ca.vertcat(R[m.slice(dae.system.leader)], Fs)
    return ca.Function(f"rates_{i}", args, [Y, dY, ddY, Fs, m.twist(Y, dY), m.twist_dot(Y, dY, ddY), Fc],
                       ["p", "dp", "ddp", "s", "ds", "dds", "theta"], ["Y", "dY", "ddY", "Fs", "nu", "dnu", "Fc"])


def phase_samples(tr, t: np.ndarray, interval: np.ndarray | None = None):
    """(interval, unit time) of each time ``t`` (on the given intervals, else the mesh's own)."""
    t = np.asarray(t, float)
    i = tr.interval_of(t) if interval is None else np.asarray(interval)
    return i, (t - tr.t_mesh[i]) / tr.h[i]


def output_trajectories(dae, tr, w: np.ndarray, t: np.ndarray) -> Trajectories:
    """The trajectories of the solution ``w`` at the times ``t`` (s), the unknowns' rates (and the
    algebraic unknowns' values) from the rows (:func:`rates_function`), every equation row
    holding; the residual recomputed numerically (:meth:`Trajectories.close`)."""
    t = np.asarray(t, float)
    i, tau = phase_samples(tr, t)
    traj = Trajectories(dae, tr, w, t, interval=i, tau=tau, close=False)
    Y, dY, ddY, Fs = traj.Y.copy(), traj.dY.copy(), traj.ddY.copy(), traj.Fs.copy()
    theta = dae.theta_values
    for ph in np.unique(traj.phase):
        mask = traj.phase == ph
        M = int(mask.sum())
        vals = [tr.sample_at(w, i[mask], tau[mask], r) for r in range(3)]
        jet = signal_jet(dae, int(ph), t[mask])
        out = evaluate(rates_function(dae, int(ph)), M, *vals, *jet, theta)
        for arr, v in zip((Y, dY, ddY, Fs), out[:4]):
            arr[mask] = v.T
    traj.Y, traj.dY, traj.ddY, traj.Fs = Y, dY, ddY, Fs
    traj.close()
    return traj
