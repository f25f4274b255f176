"""``method: book`` — the stepwise algorithms of sections 5.4.1–5.4.4.

1. The system starts in static equilibrium at ``t_start`` (Steps 1–3: statics with the
   prescribed node's pose and the followers' start forces as knowns).
2. Gripping phases (Steps 4–5): the follower forces follow their profiles; the unknown nodes
   follow from the DAE of :mod:`ocp.methods.book.formulation` (algebraic when massless and undamped,
   integrated otherwise).
3. Motion phases, Stage 1 (Steps 4–9): with ``forces: coordinated`` the follower forces come from
   the rigid transfer of the end-of-gripping loaded state (237), rotated forces (238), gravity
   correction and the rigid-motion dynamic forces (244); prescribed forces are used as given
   ("simultaneous change in gripping").  Stage 2 (Step 10): the same DAE with those inputs.
4. Joint motions and torques (Steps 6–7, 11–12) are added by :mod:`ocp.pipeline` from the contact
   trajectories and forces.

Algebraic phases are solved sample by sample with CasADi's Newton rootfinder; phases with
differential states are integrated with CVODES on the output grid, the algebraic unknowns
eliminated by a Newton solve inside the right-hand side.  Velocities and accelerations
of algebraic unknowns are exact: they follow from differentiating the equations along the
solution (implicit-function theorem), with the profiles' symbolic derivatives.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ocp.core import progress
from ocp.errors import SolveError
from ocp.model.elastic import ElasticModel
from ocp.model.task import Task
from ocp.methods.book.formulation import build_phase, solve_rates, total_derivatives
from ocp.methods.book.newton_statics import newton_statics
from ocp.methods.book.statics import solve_statics


def _pack(values: dict, kind_parts) -> np.ndarray:
    return np.concatenate([values[nm][k] for nm, k, _ in kind_parts]) if kind_parts else np.zeros(0)


def _newton(fun: ca.Function, n: int):
    z, t, xx = ca.SX.sym("z", n), ca.SX.sym("t"), ca.SX.sym("x", 0)
    res = ca.Function("alg", [z, t], [fun(t, xx, z)])
    return ca.rootfinder("statics", "newton", res, {"abstol": 1e-13, "max_iter": 50, "error_on_fail": False})


def statics_at_start(task: Task, t0: float):
    """Steps 1–3: the linear statics (217)–(230) at ``t0`` with the book's knowns.

    Object conditions: y_0 and the hovering object force F_e0 = G_0, with the followers' forces
    F_es = G_s + F_s known — variant (222).  Leader conditions: y_v, F_e0 = G_0 and F_es known —
    variant (229)–(230).  A positioned coordinate (``positions``) gives its displacement instead of
    its force: (219)/(221) for object conditions, (227)/(228) for leader conditions; on a support
    the object's force is unknown, and the leader's displacement (object conditions: (217) with
    every follower positioned) or the object's, y_0 = 0 (leader conditions: (223) with every
    follower positioned), is known instead (:func:`start_knowns`).  Returns the
    :class:`~ocp.methods.book.statics.Statics` in twist coordinates.
    """
    model = task.model
    known_y, known_F = start_knowns(task, t0)
    partial = any(np.isnan(v).any() for v in (*known_y.values(), *known_F.values()))
    if not model.linear and not partial:  # a nonlinear element: (217)-(230) no longer hold, Newton on the model
        return newton_statics(model, known_y, known_F)
    # (per coordinate knowns on a nonlinear element: the linear statics is the start's guess)
    return solve_statics(model.K, model.names, model.n, known_y, known_F)


def start_knowns(task: Task, t0: float) -> tuple[dict, dict]:
    """The knowns of the statics at ``t0`` (the first phase): node -> displacement (twist increment
    from the unloaded pose) and node -> elastic force, NaN where a coordinate's is not known."""
    model, system, ph = task.model, task.system, task.phases[0]
    n, forces, obj = model.n, ph.forces or {}, system.object
    sph = system.phases[0]
    pres = task.prescribed
    Yp = ph.pose.evaluate([t0])[0]
    known_y = {pres: model.space.increment(model.Yu[model.slice(pres)], Yp)}
    R0 = np.asarray(model.object_rotation(Yp if pres == obj else model.Yu[model.slice(obj)]))
    known_F = {}
    if not sph.supported:
        known_F[obj] = model.G[model.slice(obj)]  # hovering: F_e0 = G_0
    elif pres != obj:
        known_y[obj] = np.zeros(n)  # the support holds the object at its unloaded pose
    if system.leader in forces:  # on a support, the leader's force given instead of its position: (218)
        w = forces[system.leader].signal.evaluate([t0])[0]
        if forces[system.leader].frame == "object":
            w = np.asarray(model.space.rotate_wrench(ca.DM(R0), ca.DM(w))).ravel()
        known_F[system.leader] = model.G[model.slice(system.leader)] + w
    for nm, pos in sph.positions.items():
        Yu = model.Yu[model.slice(nm)]
        target = Yu.copy()
        target[list(pos.coords)] = pos.signal.evaluate([t0])[0][list(pos.coords)]
        y = np.asarray(model.space.increment(Yu, target), float).ravel()
        mask = np.zeros(n, bool)
        mask[list(pos.coords)] = True
        known_y[nm] = np.where(mask, y, np.nan)
    for s in system.followers:
        w = forces[s].signal.evaluate([t0])[0] if s in forces else np.zeros(n)
        if s in forces and forces[s].frame == "object":
            w = np.asarray(model.space.rotate_wrench(ca.DM(R0), ca.DM(w))).ravel()
        F = model.G[model.slice(s)] + w
        if s in sph.positions:
            F[list(sph.positions[s].coords)] = np.nan
        known_F[s] = F
    return known_y, known_F


def _initial_state(model: ElasticModel, dae, t0: float, guess_statics=None) -> dict:
    """Static equilibrium at ``t0``: all unknown velocities and accelerations zero.

    Newton on the full nonlinear model, started from the linear statics of Steps 1–3.
    """
    n, names = model.n, dae.unknown
    Ysym = ca.SX.sym("Y", n * len(names))
    t = ca.SX.sym("t")
    vals = {nm: {"Y": Ysym[n * i:n * i + n], "dY": ca.DM.zeros(n), "ddY": ca.DM.zeros(n)} for i, nm in enumerate(names)}
    x = ca.vertcat(*[vals[nm][k] for nm, k, _ in dae.x_parts]) if dae.x_parts else ca.DM(0, 1)
    z = ca.vertcat(*[vals[nm][k] for nm, k, _ in dae.z_parts])
    eq = ca.Function("eq", [Ysym, t], [dae.static(t, x, z)])
    rf = ca.rootfinder("initial_statics", "newton", eq, {"abstol": 1e-13, "max_iter": 100, "error_on_fail": False})
    if guess_statics is None:
        guess = np.concatenate([model.Yu[model.slice(nm)] for nm in names])
    else:
        guess = np.concatenate([model.space.moved(model.Yu[model.slice(nm)], guess_statics.node(nm)[0]) for nm in names])
    Y = np.asarray(rf(guess, t0)).ravel()
    res = np.abs(np.asarray(eq(Y, t0))).max() if np.all(np.isfinite(Y)) else np.inf
    if not res <= _TOL * _force_scale(model):
        raise SolveError(
            f"book: no static equilibrium at the start (t = {t0} s): Newton ended with residual {res:.3g} N "
            "(the prescribed forces may exceed what the connections can carry)"
        )
    return {nm: {"Y": Y[n * i:n * i + n], "dY": np.zeros(n), "ddY": np.zeros(n)} for i, nm in enumerate(names)}


def _solve_phase(model, dae, tt: np.ndarray, state: dict):
    """x and z on the phase samples ``tt`` (shape (N, nx), (N, nz))."""
    x0 = _pack(state, dae.x_parts)
    z0 = _pack(state, dae.z_parts)
    if dae.nx == 0:
        rf = _newton(dae.g, dae.nz)
        # each sample warm-started from the previous one: the same Newton solves, in order, in one call
        Z = np.asarray(rf.mapaccum(tt.size)(z0, tt[None, :])).reshape(dae.nz, tt.size).T
        _check(model, dae, tt, np.zeros((tt.size, 0)), Z)
        return np.zeros((tt.size, 0)), Z
    t, x, z = ca.SX.sym("t"), ca.SX.sym("x", dae.nx), ca.SX.sym("z", dae.nz)
    # The algebraic unknowns are eliminated by a Newton solve inside the right-hand side, so
    # CVODES integrates an ODE in x alone: robust at phase starts where a prescribed velocity
    # jumps (the book's motion profile does) and free of IDAS' consistent-initialization issues.
    rf = ca.rootfinder("algebraic", "newton", ca.Function("a", [z, t, x], [dae.g(t, x, z)]), {"abstol": 1e-13, "error_on_fail": False})
    z0 = np.asarray(rf(z0, tt[0], x0)).ravel()
    T, Xs = ca.MX.sym("t"), ca.MX.sym("x", dae.nx)
    ode = dae.ode(T, Xs, rf(ca.DM(z0), T, Xs))
    opts = {"abstol": 1e-12, "reltol": 1e-12, "max_num_steps": 500000}
    integ = ca.integrator("phase", "cvodes", {"t": T, "x": Xs, "ode": ode}, float(tt[0]), tt[1:].tolist(), opts)
    try:
        sol = integ(x0=x0)
    except RuntimeError as err:
        raise SolveError(f"book: integration of the phase starting at t = {tt[0]:g} s failed: {str(err).splitlines()[-1]}") from None
    X = np.hstack([x0[:, None], np.asarray(sol["xf"]).reshape(dae.nx, -1)]).T
    Z = np.tile(z0, (tt.size, 1))
    Z = np.asarray(rf.map(tt.size)(Z.T, tt[None, :], X.T)).T
    _check(model, dae, tt, X, Z)
    return X, Z


_TOL = 1e-9  # equations' residual, relative to the largest force of the system


def _force_scale(model) -> float:
    return max(float(np.abs(model.G).max()), 1.0)


def _check(model, dae, tt, X, Z) -> None:
    """Every sample must satisfy the phase equations; name the first that does not."""
    G = np.asarray(dae.g.map(tt.size)(tt[None, :], X.T, Z.T)).T
    bad = ~np.isfinite(G).all(axis=1) | (np.abs(G).max(axis=1) > _TOL * max(_force_scale(model), np.abs(Z).max()))
    if bad.any():
        k = int(np.argmax(bad))
        raise SolveError(
            f"book: the nominal equations are not satisfied at t = {tt[k]:.6g} s (residual {np.abs(G[k]).max():.3g} N); "
            "the Newton solve of the algebraic unknowns did not converge there"
        )


def _outputs(dae, tt, X, Z):
    """All nodes' Y, dY, ddY and the contacts' forces on the phase samples."""
    N = tt.size
    dz_terms, ddz_terms = total_derivatives(dae)
    gz, rhs1 = dz_terms.map(N)(tt[None, :], X.T, Z.T)
    m = dae.nz
    gz = np.asarray(gz).reshape(m, N, m).transpose(1, 0, 2)
    Zd = solve_rates(gz, np.asarray(rhs1).T)
    rhs2 = np.asarray(ddz_terms.map(N)(tt[None, :], X.T, Z.T, Zd.T)).T
    Zdd = solve_rates(gz, rhs2)
    Y, dY, ddY, Fc = (np.asarray(v).T for v in dae.full.map(N)(tt[None, :], X.T, Z.T, Zd.T, Zdd.T))
    return Y, dY, ddY, Fc


def _state_at_end(model, dae, Y, dY, ddY) -> dict:
    return {nm: {"Y": Y[-1, model.slice(nm)], "dY": dY[-1, model.slice(nm)], "ddY": ddY[-1, model.slice(nm)]} for nm in dae.unknown}


def solve_arrays(task: Task, record: list | None = None) -> dict:
    """Run the book method on ``task``; return the time grid and stacked arrays (internal node order).

    Returns a dict with ``t`` (N,), ``Y``, ``dY`` (generalized rates), ``ddY``, ``nu``
    (twists), ``dnu``, ``Fc`` (world contact forces, contacts in internal order) and timings.
    With a list ``record``, each phase's solution is appended to it as a dict: ``idx`` (its
    output samples), ``X``, ``Z`` (states and algebraic unknowns on them) and ``grip_end``
    (the end-of-gripping state it was given): what :mod:`ocp.methods.book.sensitivity` differentiates.
    """
    model, t_all, index = task.model, task.system.t, task.system.index
    size, nc = model.size, model.n * (len(model.names) - 1)
    out = {k: np.full((t_all.size, size), np.nan) for k in ("Y", "dY", "ddY")}
    out["Fc"] = np.full((t_all.size, nc), np.nan)
    state, grip_end = None, None
    timings = {}
    for i, (ph, idx) in progress.steps("phases", enumerate(zip(task.phases, index)), label=lambda p: p[1][0].name):
        tic = time.perf_counter()
        tt = t_all[idx]
        dae = build_phase(task, i, grip_end)
        if state is None:
            state = _initial_state(model, dae, float(tt[0]), statics_at_start(task, float(tt[0])))
        X, Z = _solve_phase(model, dae, tt, state)
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Z))):
            raise SolveError(f"book: phase {ph.name!r} produced non-finite values (first at t = {tt[np.argmax(~np.isfinite(np.hstack([X, Z])).any(axis=1))]:.6g} s)")
        Y, dY, ddY, Fc = _outputs(dae, tt, X, Z)
        if record is not None:
            record.append({"idx": idx, "X": X, "Z": Z, "grip_end": grip_end})
        first = 0 if i == 0 else 1  # the boundary sample belongs to the phase that ends there
        for key, arr in (("Y", Y), ("dY", dY), ("ddY", ddY), ("Fc", Fc)):
            out[key][idx[first:]] = arr[first:]
        state = _state_at_end(model, dae, Y, dY, ddY)
        if ph.kind == "gripping":  # the end-of-gripping loaded state, carried by Stage 1
            grip_end = ({nm: Y[-1, model.slice(nm)] for nm in model.names},
                        {nm: Fc[-1, model.slice(nm)] for nm in model.names[:-1]})
        timings[f"phase.{ph.name}"] = time.perf_counter() - tic
    nu = np.asarray(model.twist.map(t_all.size)(out["Y"].T, out["dY"].T)).T
    dnu = np.asarray(model.twist_dot.map(t_all.size)(out["Y"].T, out["dY"].T, out["ddY"].T)).T
    return {"t": t_all, "nu": nu, "dnu": dnu, "timings": timings, **out}
