"""Derivatives of the book nominal with respect to spec leaves ``theta``, through the book's own steps.

The book's nominal is a chain of solves (:mod:`ocp.methods.book.solver`); each is differentiated where
it is, at its converged solution, with the model and the phase equations written in ``theta``
(a task whose system is built with parameters, :func:`ocp.pipeline.system_of` with ``theta``;
:func:`ocp.methods.book.formulation.build_phase` with ``p``):

1. the static equilibrium at the start, ``g(t0, Y, 0, θ) = 0``: implicit-function theorem,
   ``dY/dθ = −g_Y⁻¹ g_θ``;
2. an algebraic phase, ``g(t, z, θ) = 0`` at every sample: ``dz/dθ = −g_z⁻¹ g_θ``;
3. a phase with states, ``ẋ = f(t, x, z(t, x, θ), θ)``: CVODES' forward sensitivities of the
   integrator with ``θ`` as its parameter, seeded with the derivative of the phase's start state
   (the previous phase's end), then ``z`` as in 2 with ``g_x dx/dθ`` added;
4. the rates of the algebraic unknowns (``g_z ż + r₁ = 0``, ``g_z z̈ + r₂ = 0``, see
   :func:`ocp.methods.book.formulation.total_derivatives`) by the same theorem on those linear
   equations, and the node columns through the phase's output Function;
5. a coordinated phase carries the end-of-gripping state: it enters its equations as extra
   parameters whose derivatives are the gripping phase's last sample's.

No finite differences: every derivative is a CasADi Jacobian at the solution and a linear solve.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.errors import SpecError
from ocp.model.task import Task
from ocp.results.columns import node_columns
from ocp.methods.book.formulation import build_phase
from ocp.methods.book.solver import solve_arrays


def book_sensitivities(task: Task, return_arrays: bool = False):
    """``d(column)/d(θ)`` of the book nominal's node columns on the output grid.

    Parameters
    ----------
    task : Task
        Of a system built with the parameters θ to differentiate in
        (:func:`ocp.pipeline.system_of` with :func:`ocp.spec.parameters.parameters_of`).

    Returns
    -------
    dict of str to numpy.ndarray, shape (M, len(theta))
        Keyed by the nominal's column names (``Y.<node>.<coord>``, ``dY``, ``ddY`` as twists
        and their rates, ``F.<contact>.<coord>``); the unit of an entry is the column's unit
        over the parameter's unit.

    With ``return_arrays``: ``(derivatives, arrays)``, the book's own arrays of the same solve
    (:func:`ocp.methods.book.solver.solve_arrays`), for the nominal.

    Raises
    ------
    SpecError
        A phase with ``forces: distributed`` (its forces come from a per-sample QP, which is
        not differentiated here).
    ValueError
        A task whose system has no parameters.
    """
    for ph in task.system.phases:
        if ph.forces == "distributed":
            raise SpecError(f"phases[{ph.index}].forces", "expected prescribed or coordinated forces: the sensitivities "
                            "of a distributed load (its per-sample QP) are not available")
    theta, model = task.theta, task.model
    if theta is None:
        raise ValueError("expected a task whose system is built with parameters (ocp.pipeline.system_of(spec, theta))")
    record: list = []
    arr = solve_arrays(task, record)
    t_all = task.system.t
    M, nth, n = t_all.size, len(theta), model.n
    d = {k: np.zeros((M, model.size, nth)) for k in ("Y", "nu", "dnu")}
    d["Fc"] = np.zeros((M, n * (len(model.names) - 1), nth))
    end = None  # derivative of the unknown nodes' Y and dY at the end of the previous phase
    grip = None  # derivative of the end-of-gripping state: node -> (dY_end, dF_end)
    for i, (ph, rec) in enumerate(zip(task.phases, record)):
        tt = t_all[rec["idx"]]
        p, p_val, dp, grip_sym = _phase_parameters(task, ph, theta, rec["grip_end"], grip)
        dae = build_phase(task, i, grip_sym, p=p, theta=theta.symbol)
        if end is None:
            end = _start_derivative(model, dae, float(tt[0]), arr["Y"][0], p, p_val, dp)
        out = _phase_derivatives(model, dae, tt, rec["X"], rec["Z"], end, p, p_val, dp)
        first = 0 if i == 0 else 1  # the boundary sample belongs to the phase that ends there
        for key in d:
            d[key][rec["idx"][first:]] = out[key][first:]
        end = {nm: {"Y": out["Y"][-1][model.slice(nm)], "dY": out["dY"][-1][model.slice(nm)]} for nm in dae.unknown}
        if ph.kind == "gripping":
            grip = {nm: (out["Y"][-1][model.slice(nm)], out["Fc"][-1][model.slice(nm)] if nm in model.names[:-1] else None)
                    for nm in model.names}
    cols = [node_columns(task.system, d["Y"][..., j], d["nu"][..., j], d["dnu"][..., j], d["Fc"][..., j])[0]
            for j in range(nth)]
    out = {key: np.stack([c[key] for c in cols], axis=1) for key in cols[0]} if cols else {}
    return (out, arr) if return_arrays else out


def book_node_sensitivities(task: Task):
    """(nominal, ∂columns/∂θ as (M, k) arrays, units) of the book method: one book solve, whose
    arrays make the nominal, checked as ``ocp solve`` checks one (:func:`ocp.results.acceptance.checked`,
    without joints: :mod:`ocp.outputs.sensitivity.joints` adds them with their derivatives).

    Raises
    ------
    SolveError
        The nominal violates Newton's law.
    """
    from ocp.results.acceptance import checked
    from ocp.methods.book import nominal_of_arrays

    # the model in theta has the spec's numeric Functions
    columns, arrays = book_sensitivities(task, return_arrays=True)
    nominal = checked(task, nominal_of_arrays(task, arrays), "book", joints=False)
    return nominal, columns, {c: nominal.units[c] for c in columns}


def _phase_parameters(task: Task, ph, theta, grip_end, grip):
    """The DAE's parameter column p, its value, dp/dθ and the symbols of the carried state."""
    nth = len(theta)
    if ph.source != "coordinated":
        return theta.symbol, theta.values, np.eye(nth), None
    n, names, followers = task.n, task.model.names, task.system.followers
    Ys = {s: ca.SX.sym(f"Y_end_{s}", n) for s in names}  # Stage 1 carries every node (5.4.3/5.4.4)
    Fs = {s: ca.SX.sym(f"F_end_{s}", n) for s in followers}
    p = ca.vertcat(theta.symbol, *[Ys[s] for s in names], *[Fs[s] for s in followers])
    Y_end, F_end = grip_end
    p_val = np.concatenate([theta.values, *[Y_end[s] for s in names], *[F_end[s] for s in followers]])
    dp = np.vstack([np.eye(nth), *[grip[s][0] for s in names], *[grip[s][1] for s in followers]])
    return p, p_val, dp, (Ys, Fs)


def _start_derivative(model, dae, t0: float, Y0: np.ndarray, p, p_val, dp) -> dict:
    """Step 1: the static equilibrium at the start, by the implicit-function theorem."""
    n, names = model.n, dae.unknown
    Ysym = ca.SX.sym("Y", n * len(names))
    vals = {nm: {"Y": Ysym[n * k:n * k + n], "dY": ca.DM.zeros(n), "ddY": ca.DM.zeros(n)} for k, nm in enumerate(names)}
    x = ca.vertcat(*[vals[nm][k] for nm, k, _ in dae.x_parts]) if dae.x_parts else ca.DM(0, 1)
    z = ca.vertcat(*[vals[nm][k] for nm, k, _ in dae.z_parts])
    eq = dae.static(t0, x, z, p)
    jac = ca.Function("start_jac", [Ysym, p], [ca.jacobian(eq, Ysym), ca.jacobian(eq, p)])
    Yv = np.concatenate([Y0[model.slice(nm)] for nm in names])
    gY, gp = (np.asarray(a) for a in jac(Yv, p_val))
    dY = -np.linalg.solve(gY, gp @ dp)
    return {nm: {"Y": dY[n * k:n * k + n], "dY": np.zeros((n, dp.shape[1]))} for k, nm in enumerate(names)}


def _batched(fn: ca.Function, N: int, *args) -> list[np.ndarray]:
    """Outputs of ``fn`` mapped over N samples (inputs (N, ·) or one column), each (N, rows, cols)."""
    cols = [np.asarray(a, dtype=float) for a in args]
    ins = [a.T if a.ndim == 2 else np.tile(a[:, None], (1, N)) for a in cols]
    res = fn.map(N)(*ins)
    res = res if isinstance(res, (list, tuple)) else [res]
    out = []
    for k, r in enumerate(res):
        r = _dense(r)
        rows, c = fn.size1_out(k), fn.size2_out(k)
        out.append(r.reshape(rows, N, c).transpose(1, 0, 2))
    return out


def _dense(r: ca.DM) -> np.ndarray:
    """A DM as a numpy array, read through its structural nonzeros (the Jacobians are sparse)."""
    sp = r.sparsity()
    out = np.zeros(r.shape)
    cols = np.repeat(np.arange(r.shape[1]), np.diff(np.asarray(sp.colind())))
    out[np.asarray(sp.row(), dtype=int), cols] = np.asarray(r.nonzeros())
    return out


def _phase_derivatives(model, dae, tt, X, Z, start: dict, p, p_val, dp) -> dict:
    """Steps 2–4 on one phase: derivatives of every node's columns at its samples."""
    N, nth, nx, nz = tt.size, dp.shape[1], dae.nx, dae.nz
    t, x, z = ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("z", nz)
    zd, zdd = ca.SX.sym("zd", nz), ca.SX.sym("zdd", nz)
    g, f = dae.g(t, x, z, p), dae.ode(t, x, z, p)
    s = ca.vertcat(t, x, z)
    gz = ca.jacobian(g, z)
    h1 = gz @ zd + ca.jtimes(g, s, ca.vertcat(1, f, ca.DM.zeros(nz)))
    w = ca.vertcat(1, f, zd)
    h2 = gz @ zdd + ca.jtimes(ca.jtimes(g, s, w), s, w)
    Yo, dYo, ddYo, Fco = dae.full(t, x, z, zd, zdd, p)
    nu, dnu = model.twist(Yo, dYo), model.twist_dot(Yo, dYo, ddYo)
    o = ca.vertcat(Yo, dYo, nu, dnu, Fco)
    v = ca.vertcat(x, z, zd, zdd, p)
    ins = [t, x, z, zd, zdd, p]
    jac = ca.Function("phase_jac", ins, [gz, ca.jacobian(g, x), ca.jacobian(g, p),
                                         ca.jacobian(h1, ca.vertcat(x, z, p)), ca.jacobian(h2, ca.vertcat(x, z, zd, p)),
                                         ca.jacobian(o, v)])
    # the rates at the solution, as the solver computes them: h1 = 0 at ż, h2 = 0 at z̈
    zero = ca.DM.zeros(nz)
    terms = ca.Function("rate_terms", [t, x, z, zd, p], [gz, ca.substitute(h1, zd, zero), ca.substitute(h2, zdd, zero)])
    T = tt[:, None]
    gzv, r1, _ = _batched(terms, N, T, X, Z, np.zeros((N, nz)), p_val)
    Zd = -np.linalg.solve(gzv, r1)[..., 0]
    _, _, r2 = _batched(terms, N, T, X, Z, Zd, p_val)
    Zdd = -np.linalg.solve(gzv, r2)[..., 0]
    Gz, Gx, Gp, H1, H2, O = _batched(jac, N, T, X, Z, Zd, Zdd, p_val)
    # state derivatives
    dx0 = np.concatenate([start[nm][k] for nm, k, _ in dae.x_parts]) if nx else np.zeros((0, nth))
    dX = _state_sensitivities(dae, tt, X, Z, p, p_val, dx0, dp)
    DP = np.broadcast_to(dp, (N, *dp.shape))
    dZ = -np.linalg.solve(Gz, np.einsum("nij,njk->nik", Gp, DP) + np.einsum("nij,njk->nik", Gx, dX))
    dZd = -np.linalg.solve(Gz, np.einsum("nij,njk->nik", H1, np.concatenate([dX, dZ, DP], axis=1)))
    dZdd = -np.linalg.solve(Gz, np.einsum("nij,njk->nik", H2, np.concatenate([dX, dZ, dZd, DP], axis=1)))
    dO = np.einsum("nij,njk->nik", O, np.concatenate([dX, dZ, dZd, dZdd, DP], axis=1))
    m = model.size
    return {"Y": dO[:, :m], "dY": dO[:, m:2 * m], "nu": dO[:, 2 * m:3 * m], "dnu": dO[:, 3 * m:4 * m], "Fc": dO[:, 4 * m:]}


def _state_sensitivities(dae, tt, X, Z, p, p_val, dx0, dp) -> np.ndarray:
    """Step 3: dx/dθ on the phase samples (N, nx, nθ), CVODES forward sensitivities seeded
    with the start state's derivative and dp/dθ (nothing to integrate without states)."""
    N, nx, nth = tt.size, dae.nx, dp.shape[1]
    if nx == 0:
        return np.zeros((N, 0, nth))
    t, x, z = ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("z", dae.nz)
    rf = ca.rootfinder("algebraic_p", "newton", ca.Function("a", [z, t, x, p], [dae.g(t, x, z, p)]),
                       {"abstol": 1e-13, "error_on_fail": False})
    T, Xs, P = ca.MX.sym("t"), ca.MX.sym("x", nx), ca.MX.sym("p", p.shape[0])
    ode = dae.ode(T, Xs, rf(ca.DM(Z[0]), T, Xs, P), P)
    opts = {"abstol": 1e-12, "reltol": 1e-12, "max_num_steps": 500000, "fsens_err_con": True}
    integ = ca.integrator("phase_sens", "cvodes", {"t": T, "x": Xs, "p": P, "ode": ode}, float(tt[0]), tt[1:].tolist(), opts)
    X0, P0 = ca.MX.sym("x0", nx), ca.MX.sym("p0", p.shape[0])
    xf = ca.vec(integ(x0=X0, p=P0)["xf"])
    seeds = ca.DM(np.vstack([dx0, dp]))
    sens = ca.Function("sens", [X0, P0], [ca.jtimes(xf, ca.vertcat(X0, P0), seeds)])
    S = np.asarray(sens(X[0], p_val)).reshape(N - 1, nx, nth)
    return np.concatenate([dx0[None], S], axis=0)
