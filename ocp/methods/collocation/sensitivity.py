"""Parametric sensitivities of a collocation nominal: the implicit-function theorem on the solved NLP.

The NLP's parameter vector ``par`` (:attr:`~.transcription.Transcription.par`) holds the model's
``theta`` and the prescribed signals at the intervals' points.  At a solution ``w*`` of

- a square system ``g(w, par) = 0`` (feasibility mode): ``J_w dw = −J_par dpar``, one sparse LU
  of the same Jacobian Newton used, for every direction at once;
- an optimization (optimal mode, IPOPT): the KKT system of the equality rows and the active
  inequality rows (multiplier above ``ACTIVE`` relative), with the Hessian of the Lagrangian,
  ``[H Aᵀ; A 0] (dw, dλ) = −(∂²L/∂w∂par · dpar, ∂g_A/∂par · dpar)``; the active set is assumed
  not to change (strict complementarity), which is what a first-order sensitivity means.

``J_w``, ``J_par`` and ``H`` are the interval-wise derivatives (:mod:`.derivatives`); the mixed
second derivative is CasADi's forward derivative of the Lagrangian's gradient along each
direction.  The node columns' derivatives then follow by CasADi's forward mode through the
phase's one output Function (:func:`.rates.rates_function`): the same map that makes the
nominal's columns (rates from the rows included), differentiated, not re-sampled.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.sparse import bmat, csc_matrix, vstack
from scipy.sparse.linalg import splu

from ocp.core import caches
from ocp.errors import ModelError
from ocp.core.maps import mapped
from ocp.methods.collocation.derivatives import IntervalDerivatives
from ocp.methods.collocation.rates import phase_samples, rates_function, signal_jet

ACTIVE = 1e-7  # an inequality row is active when |λ| exceeds this fraction of the largest |λ|


def _csc(M: ca.DM) -> csc_matrix:
    sp = M.sparsity()
    return csc_matrix((np.asarray(M.nonzeros(), float), np.asarray(sp.row()), np.asarray(sp.colind())), shape=sp.shape)


def solution_sensitivity(run, dpar: np.ndarray) -> np.ndarray:
    """``dw/dpar · dpar`` at the run's solution: shape (unknowns, directions).

    Parameters
    ----------
    run : ocp.methods.collocation.method.CollocationRun
        A solved run (status ok).
    dpar : (n_par, k) array
        Directions in the NLP's parameter space (a column per parameter of interest).

    Raises
    ------
    ModelError
        When the solution's linearization is singular, or the run is not solved.
    """
    tr, res = run.tr, run.result
    if not res.status.ok:
        raise ModelError(f"sensitivities need a solved nominal, the solver ended {res.status.value}")
    dpar = np.asarray(dpar, float).reshape(tr.par.numel(), -1)
    x, par = run.w, tr.parameter_values()
    C = tr.constraints
    eq = np.flatnonzero(C.lb == C.ub)
    square = eq.size == tr.variables.size and (run.opts.mode == "feasibility" or res.lam_g is None)
    D = IntervalDerivatives(tr, rows="all", hessian_rows=None if square else "all", parameters=True)
    _, J = D.jac_g(x, par)
    J, Jp = _csc(J), _csc(D.jac_g_p(x, par))
    rhs_g = -(Jp @ dpar)
    if square:
        try:
            return splu(J[eq].tocsc()).solve(rhs_g[eq])
        except RuntimeError as err:
            raise ModelError(f"sensitivities: the collocation Jacobian is singular at the solution ({err})") from None
    lam = res.lam_g
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    active = np.flatnonzero((C.lb == C.ub) | (np.abs(lam) > ACTIVE * scale))
    # active bounds of the unknowns (optimal mode: joint limits on q, q̇): rows of the identity,
    # the bound's value a number, so their right-hand side is zero
    lam_x = res.lam_x if res.lam_x is not None else np.zeros(x.size)
    bounded = np.isfinite(tr.variables.lb) | np.isfinite(tr.variables.ub)
    at_bound = np.flatnonzero(bounded & (np.abs(lam_x) > ACTIVE * max(1.0, float(np.max(np.abs(lam_x), initial=0.0)))))
    Ib = csc_matrix((np.ones(at_bound.size), (np.arange(at_bound.size), at_bound)), shape=(at_bound.size, x.size))
    Hu = _csc(D.hess_lag(x, par, 1.0, lam))
    H = Hu + Hu.T - csc_matrix((Hu.diagonal(), (np.arange(Hu.shape[0]), np.arange(Hu.shape[0]))), shape=Hu.shape)
    A = vstack([J[active], Ib], format="csc")
    K = bmat([[H, A.T], [A, None]], format="csc")
    # ∂²L/∂w∂par · dpar: CasADi's forward derivative of the Lagrangian's gradient along each direction
    w, p, lg = tr.w, tr.par, ca.MX.sym("lam_g", C.size)
    gradL = ca.gradient(tr.f + ca.dot(lg, tr.g), w)
    dp = ca.MX.sym("dp", p.numel())
    mixed = ca.Function("mixed", [w, p, lg, dp], [ca.jtimes(gradL, p, dp)])
    Mw = np.column_stack([np.asarray(mixed(x, par, lam, dpar[:, j])).ravel() for j in range(dpar.shape[1])]) \
        if dpar.shape[1] else np.zeros((x.size, 0))
    rhs = np.vstack([-Mw, rhs_g[active], np.zeros((at_bound.size, rhs_g.shape[1]))])
    try:
        sol = splu(K).solve(rhs)
    except RuntimeError as err:
        raise ModelError(f"sensitivities: the KKT matrix is singular at the solution ({err}); an active set that "
                         "changes under the parameter has no first-order sensitivity") from None
    return sol[:x.size]


def _tangent_function(dae, i: int, k: int) -> ca.Function:
    """``(inputs, seeds) -> d(Y, nu, dnu, Fc)`` of :func:`.rates.rates_function` along ``k`` directions at
    once (each seed a matrix of ``k`` columns): its forward derivative."""
    def make():
        F = rates_function(dae, i)
        ins = [ca.SX.sym(F.name_in(j), F.sparsity_in(j)) for j in range(F.n_in())]
        seeds = [ca.SX.sym("d_" + F.name_in(j), F.size1_in(j), k) for j in range(F.n_in())]
        out = F(*ins)
        sel = ca.vertcat(out[0], out[4], out[5], out[6])
        return ca.Function(f"rates_tangent_{i}_{k}", ins + seeds,
                           [ca.jtimes(sel, ca.vertcat(*ins), ca.vertcat(*seeds))])

    return caches.kept_on(dae, "rate_tangents", (i, k), make)


def node_sensitivities(run, t: np.ndarray, dw: np.ndarray, ds_of=None, dtheta: np.ndarray | None = None):
    """Derivatives of the stacked node arrays at times ``t`` along each direction.

    The nominal's node arrays are :func:`.rates.rates_function` of the polynomials' values and
    rates, the signals' jet and ``theta``; their derivatives are that Function's forward
    derivative along the directions' changes of those inputs: the same map, differentiated.

    Parameters
    ----------
    run : CollocationRun
    t : (M,) array
        Times (s), the output grid usually.
    dw : (n_w, k) array
        :func:`solution_sensitivity`'s result.
    ds_of : callable (phase index, times) -> (3, n_s, M, k), optional
        Derivatives of the phase's signals and of their first two time derivatives
        (:func:`.rates.signal_jet`) at those times along each direction (None: the directions
        leave the signals alone).
    dtheta : (n_theta, k) array, optional
        The directions' ``theta`` components.

    Returns
    -------
    dict
        ``Y``, ``nu``, ``dnu``, ``Fc``: arrays (k, M, size) of the stacked poses, twists, twist
        rates and contact forces' derivatives, internal node order.
    """
    tr, dae = run.tr, run.dae
    t = np.atleast_1d(np.asarray(t, float))
    k = dw.shape[1]
    size, n_c = dae.model.size, dae.model.n * len(dae.model.names[:-1])
    out = {"Y": np.zeros((k, t.size, size)), "nu": np.zeros((k, t.size, size)),
           "dnu": np.zeros((k, t.size, size)), "Fc": np.zeros((k, t.size, n_c))}
    phase = dae.task.phase_of(t)
    theta0 = dae.theta_values
    dtheta = np.zeros((theta0.size, k)) if dtheta is None else np.asarray(dtheta, float).reshape(theta0.size, k)
    sizes = [size, size, size, n_c]
    for i in np.unique(phase):
        mask = phase == i
        tm = t[mask]
        M = tm.size
        interval, tau = phase_samples(tr, tm)
        vals = [tr.sample_at(run.w, interval, tau, r) for r in range(3)]
        jet = signal_jet(dae, int(i), tm)
        djet = np.zeros((3, dae.n_signals(int(i)), M, k)) if ds_of is None else ds_of(int(i), tm)
        fn = mapped(_tangent_function(dae, int(i), k), M)

        def spread(a):  # (n, M, k) -> (n, M·k): the k columns of each sample side by side, as the map takes them
            return np.ascontiguousarray(a).reshape(a.shape[0], M * k)

        seeds = [spread(np.stack([tr.sample_at(dw[:, j], interval, tau, r) for j in range(k)], axis=2)) for r in range(3)]
        seeds += [spread(djet[r]) for r in range(3)] + [np.tile(dtheta, (1, M))]
        d = np.asarray(fn(*vals, *jet, theta0, *seeds)).reshape(-1, M, k).transpose(2, 1, 0)  # (k, M, outputs)
        start = 0
        for name, width in zip(("Y", "nu", "dnu", "Fc"), sizes):
            out[name][:, mask] = d[:, :, start:start + width]
            start += width
    return out


def collocation_sensitivities(task, options):
    """(nominal, ∂columns/∂θ as (M, k) arrays, units): the NLP solved with the system's
    parameters ``task.system.theta`` as its own, its nominal checked as ``ocp solve`` checks one
    (:func:`ocp.results.acceptance.checked`, without joints), then the implicit-function theorem
    at its solution.

    Parameters
    ----------
    task : Task
        The task of a system built with parameters (:func:`ocp.pipeline.system_of` with ``theta``).
    options : CollocationSpec
        The validated options (as :func:`ocp.methods.collocation.solve_collocation` takes them).

    Raises
    ------
    SolveError
        The collocation failed or ended other than solved (as :func:`ocp.methods.collocation.solve_collocation`).
    """
    from ocp.results.columns import node_columns
    from ocp.errors import SolveError
    from ocp.methods.collocation.method import nominal_of, run
    from ocp.methods.collocation.rates import signal_jet_jacobian

    theta = task.system.theta
    if theta is None:
        raise ValueError("expected the task of a system built with parameters (ocp.pipeline.system_of(spec, theta))")
    r = run(task, options)
    nominal = _checked(r.dae.task, nominal_of(r))
    if not nominal.meta.status.ok:
        raise SolveError(f"collocation ended {nominal.meta.status.value!r}: no sensitivities of an unsolved nominal",
                         partial=nominal, status=nominal.meta.status)
    dpar = r.tr.parameter_jacobian()
    dw = solution_sensitivity(r, dpar)
    t = r.system.t
    k = len(theta)
    d = node_sensitivities(r, t, dw, lambda i, tm: signal_jet_jacobian(r.dae, i, tm), np.eye(k))
    columns, units = {}, {}
    for j in range(k):
        cols, u = node_columns(r.system, d["Y"][j], d["nu"][j], d["dnu"][j], d["Fc"][j])
        for c, v in cols.items():
            columns.setdefault(c, np.zeros((t.size, k)))[:, j] = v
        units.update(u)
    return nominal, columns, units


def _checked(task, nominal):
    """The nominal checked as ``ocp solve`` checks one, without joints (:func:`ocp.results.acceptance.checked`)."""
    from ocp.results.acceptance import checked

    return checked(task, nominal, "collocation", joints=False)
