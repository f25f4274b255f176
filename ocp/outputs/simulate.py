"""Forward simulation of the cooperative system under the nominal torques (cf. the book's Fig. 29).

The arms (rigid, from URDF, ABA through the bridge) hold the contact nodes at their tool frames;
the connections are massless, so each contact's force on the network is its elastic (and
damping) wrench, and the object obeys Newton–Euler under the network's forces and gravity:

    q̈_i = ABA(q_i, q̇_i, τ_i(t) − J_iᵀ F_i),   F_i = F_e,i(Y) + F_d,i(Y, ν),
    W_0 ν̇_0 + b_0 = −F_e,0 − F_d,0 + G_0,       Y_i = FK_i(q_i).

``τ_i(t)`` is the nominal torque (linear interpolation between samples), optionally locally
stabilized by joint PD feedback ``K_p (q_nom − q) + K_d (q̇_nom − q̇)``.  Integrated with CVODES
from the nominal's initial state.  A nominal that is consistent (kinematics, forces, torques)
is reproduced open loop up to integration and interpolation error; that is the point of it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ocp.arms import forward_kinematics
from ocp.model.elastic import ElasticModel
from ocp.model.system import System
from ocp.errors import ModelError, SolveError
from ocp.results.nominal import Nominal


@dataclass(frozen=True)
class Simulation:
    """Simulated trajectories on the nominal's grid and their deviation from the nominal."""

    t: np.ndarray
    q: dict  # arm -> (N, nq)
    dq: dict
    Y: dict  # node -> (N, n) node poses
    deviation: dict  # name -> max |simulated − nominal| (m, rad)
    stabilized: bool
    x: np.ndarray | None = field(default=None, repr=False)  # (N, nx) the state (:func:`dynamics`)
    tau: np.ndarray | None = field(default=None, repr=False)  # (N, nq_all) joint torques applied


def _check(system: System, nominal: Nominal) -> None:
    element = system.element  # the elastic interconnection (ocp.elements.base.Element)
    if not element.simulable:  # forces of the node poses alone
        raise ModelError(f"simulate: the elastic kind {element.kind!r} is not simulated; only elements whose forces "
                         "follow from the node poses alone (a potential, such as kind: connections) are")
    for name in system.contacts:
        if name not in system.arms:
            raise ModelError(f"simulate: contact {name!r} has no arm; every contact needs one")
        if system.nodes[name].mass > 0:
            raise ModelError(f"simulate: contact {name!r} has a lumped connection mass; only massless connections are simulated")
        if not nominal.names(f"tau.{name}."):
            raise ModelError(f"simulate: the nominal has no torques for arm {name!r} (solve with joints)")


def torque_profile(nominal: Nominal, tau: np.ndarray, points: int | None) -> np.ndarray:
    """The driving torques the simulation applies, (N, n_tau).

    ``points=None``: the nominal torques at every sample.  ``points=K``: per phase, the nominal
    torques at K equally spaced instants (end points included) joined linearly — the book's
    locally stabilized variants: K = 2 is Step 6a, τ(t) = (τ^s − τ^s_0)/(t_s − t_0)·(t − t_0) + τ^s_0;
    larger K approximates the discrete torques of Step 11a by a time function.
    """
    if points is None:
        return tau
    if points < 2:
        raise ValueError(f"torque points: expected at least 2 per phase (the end points), got {points}")
    t, out = nominal.t, np.empty_like(tau)
    for ph in nominal.phases:
        sel = (t >= ph.t_start) & (t <= ph.t_end)
        knots = np.unique(np.searchsorted(t, np.linspace(ph.t_start, ph.t_end, points)).clip(0, t.size - 1))
        for j in range(tau.shape[1]):
            out[sel, j] = np.interp(t[sel], t[knots], tau[knots, j])
    return out


def network_forces(model: ElasticModel, damping: bool) -> ca.Function:
    """``F(Y, nu)``: the world wrench each node exerts on the network, stacked like ``Y``.

    The elastic wrench ``∂V/∂ε`` plus, with ``damping``, the connections' damping wrench at the
    node twists ``nu`` (N, N·m).  The one force law of every simulation engine
    (:mod:`ocp.outputs.simulate_mujoco` evaluates the same Function), so engines differ only in the
    rigid-body dynamics.
    """
    Y, nu = ca.SX.sym("Y", model.size), ca.SX.sym("nu", model.size)
    zeros = ca.DM.zeros(model.n)
    F = model.elastic(Y, zeros, zeros)
    if damping:
        F = F + model.damping(Y, nu, zeros, zeros, zeros)
    return ca.Function("network_forces", [Y, nu], [F], ["Y", "nu"], ["F"])


def simulate(system: System, nominal: Nominal, kp: float = 0.0, kd: float = 0.0, damping: bool | None = None,
             q_offset: dict | None = None, torque_points: int | None = None) -> Simulation:
    """Simulate the arms and the object of ``system`` under the nominal torques.

    Parameters
    ----------
    system : System
        The nominal's system (:func:`ocp.pipeline.system_of`): its arms, elastic model and object.
    kp, kd : float
        Joint PD gains of the local stabilization (N·m/rad, N·m·s/rad or N/m, N·s/m); 0 is open loop.
    damping : bool, optional
        Include the connections' damping; default: as in the nominal (``system.damping``).
    q_offset : dict arm -> array, optional
        Added to the arms' initial joint positions (to see the stabilization at work).
    torque_points : int, optional
        Apply the torque profile of :func:`torque_profile` instead of the nominal torques
        (the book's Steps 4a–7a / 10a–12a); with feedback (kp, kd) this is the locally
        stabilized system they simulate.
    """
    _check(system, nominal)
    damping = system.damping if damping is None else damping
    model, space, n = system.model, system.space, system.n
    arms = {name: system.arms[name] for name in system.contacts}
    t = nominal.t
    N = t.size
    dyn = dynamics(system, damping)
    nq_all = sum(arm.nq for arm in arms.values())
    x = ca.SX.sym("x", dyn.size1_in(0))
    q_x, dq_x = x[:nq_all], x[nq_all:2 * nq_all]
    # one output interval [t_k, t_k+1] at a time: the nominal inputs vary linearly across it
    s_, h = ca.SX.sym("s"), ca.SX.sym("h")
    ends = {k: ca.SX.sym(k, nq_all, 2) for k in ("tau", "q", "dq")}
    lerp = {k: v[:, 0] + s_ * (v[:, 1] - v[:, 0]) for k, v in ends.items()}
    tau = lerp["tau"] + kp * (lerp["q"] - q_x) + kd * (lerp["dq"] - dq_x)
    xdot = dyn(x, tau)[0]
    par = ca.vertcat(h, *[ca.vec(v) for v in ends.values()])
    opts = {"abstol": 1e-11, "reltol": 1e-11, "max_num_steps": 1_000_000}
    step = ca.integrator("simulation_step", "cvodes", {"t": s_, "x": x, "p": par, "ode": h * xdot}, 0.0, 1.0, opts)
    series = {kind: np.column_stack([nominal[c.replace("tau.", f"{kind}.", 1)] for a in arms for c in nominal.names(f"tau.{a}.")])
              for kind in ("tau", "q", "dq")}
    series["tau"] = torque_profile(nominal, series["tau"], torque_points)
    P = np.vstack([np.diff(t)[None, :]] + [np.vstack([series[k][:-1].T, series[k][1:].T]) for k in ("tau", "q", "dq")])
    q0 = series["q"][0].copy()
    k0 = 0
    for name, arm in arms.items():
        q0[k0:k0 + arm.nq] += np.asarray((q_offset or {}).get(name, np.zeros(arm.nq)), dtype=float)
        k0 += arm.nq
    x0 = np.concatenate([q0, series["dq"][0], nominal.block("Y", system.object)[0], nominal.block("dY", system.object)[0]])
    xs, ps = ca.MX.sym("x", x.shape[0]), ca.MX.sym("p", par.shape[0])
    run = ca.Function("run", [xs, ps], [step(x0=xs, p=ps)["xf"]])
    try:
        X = np.hstack([x0[:, None], np.asarray(run.mapaccum(N - 1)(x0, P))]).T
    except RuntimeError as err:
        raise SolveError(f"simulate: integration failed: {str(err).splitlines()[-1]}") from None
    if not np.all(np.isfinite(X)):
        raise SolveError("simulate: the simulation diverged to non-finite values")
    out_q, out_dq, k = {}, {}, 0
    for a, arm in arms.items():
        out_q[a] = X[:, k:k + arm.nq]
        k += arm.nq
    for a, arm in arms.items():
        out_dq[a] = X[:, k:k + arm.nq]
        k += arm.nq
    Yobj = X[:, k:k + n]
    applied = series["tau"] + kp * (series["q"] - X[:, :nq_all]) + kd * (series["dq"] - X[:, nq_all:2 * nq_all])
    Ysim = {name: forward_kinematics(arms[name], space, out_q[name]) for name in model.names[:-1]}
    Ysim[system.object] = Yobj
    dev = {}
    for a in arms:
        qn = np.column_stack([nominal[c] for c in nominal.names(f"q.{a}.")])
        dev[f"q.{a}"] = float(np.abs(out_q[a] - qn).max())
    for name, Ys in Ysim.items():
        dev[f"Y.{name}"] = float(np.abs(Ys - nominal.block("Y", name)).max())
    return Simulation(t=t, q=out_q, dq=out_dq, Y=Ysim, deviation=dev, stabilized=bool(kp or kd), x=X, tau=applied)


def dynamics(system: System, damping: bool | None = None) -> ca.Function:
    """``(x, tau) -> (xdot, Y, nu, dnu, F)``: the cooperative system's equations of motion.

    ``x`` stacks the arms' joint positions, then their rates (arms in the spec's contact order),
    then the object's pose and twist; ``tau`` the joint torques applied (all arms).  Outputs: the
    state's rate, every node's pose, twist and twist rate (internal order; a contact's from its
    arm's kinematics, the object's from Newton–Euler) and the world wrench each node exerts on
    the network (:func:`network_forces`).  The one model of :func:`simulate`, and what reads a
    simulated state back as a nominal (:mod:`ocp.outputs.stabilized`).
    """
    model, space, n = system.model, system.space, system.n
    damping = system.damping if damping is None else damping
    arms = {name: system.arms[name] for name in system.contacts}
    qs = {a: ca.SX.sym(f"q_{a}", arm.nq) for a, arm in arms.items()}
    dqs = {a: ca.SX.sym(f"dq_{a}", arm.nq) for a, arm in arms.items()}
    taus = {a: ca.SX.sym(f"tau_{a}", arm.nq) for a, arm in arms.items()}
    Y0, V0 = ca.SX.sym("Y0", n), ca.SX.sym("V0", n)  # object pose; object twist (world)
    Yn, nun = [], []
    for name in model.names[:-1]:
        arm = arms[name]
        p, R = arm.fk(qs[name])
        Yn.append(space.pose_of_frame(p, R))
        nun.append(space.reduce6(arm.jacobian(qs[name]) @ dqs[name]))
    Y = ca.vertcat(*Yn, Y0)
    nu = ca.vertcat(*nun, V0)
    F = network_forces(model, damping)(Y, nu)
    # object: W ν̇ + b = −F_0 + G_0 (the inertial Function is linear in ν̇: read W and b off it)
    sl0 = model.slice(system.object)
    dnu = ca.SX.sym("dnu", model.size)
    Fi = model.inertial(Y, nu, dnu)[sl0]
    zero_acc = ca.DM.zeros(model.size)
    W0 = ca.substitute(ca.jacobian(Fi, dnu)[:, sl0.start:sl0.stop], dnu, zero_acc)
    b0 = ca.substitute(Fi, dnu, zero_acc)
    dV0 = ca.solve(W0, -F[sl0] + model.G[sl0] - b0)
    ddqs = {name: arm.forward_dynamics(qs[name], dqs[name], taus[name], space.embed6(F[model.slice(name)]))
            for name, arm in arms.items()}
    # a contact's twist rate: ν = J(q) q̇ differentiated along the motion
    dnus = [ca.jacobian(nun[j], qs[name]) @ dqs[name] + ca.jacobian(nun[j], dqs[name]) @ ddqs[name]
            for j, name in enumerate(model.names[:-1])]
    x = ca.vertcat(*qs.values(), *dqs.values(), Y0, V0)
    xdot = ca.vertcat(*dqs.values(), *ddqs.values(), space.rates(Y0, V0), dV0)
    return ca.Function("dynamics", [x, ca.vertcat(*taus.values())], [xdot, Y, nu, ca.vertcat(*dnus, dV0), F],
                       ["x", "tau"], ["xdot", "Y", "nu", "dnu", "F"])


def write(sim: Simulation, nominal: Nominal, out_dir, kp: float, kd: float,
          torque_points: int | None = None, tolerance: float = 1e-3, engine: str = "pinocchio",
          stem: str = "simulation", extra: dict | None = None) -> dict:
    """``simulation.csv`` (t, simulated q, dq and node poses) and ``simulation.json``.

    The CSV uses the nominal's own column names (``q.<arm>.<joint>``, ``dq.…``,
    ``Y.<node>.<coord>``), so a column of one file is compared with the same column of
    ``nominal.csv``.  The JSON records what was simulated (mode, gains, torque points), the
    largest deviations (m or rad, with units), the tolerance and the verdict.  ``engine`` is
    recorded (``"engine"``); another engine writes ``<stem>.csv`` / ``<stem>.json`` (e.g.
    ``simulation_mujoco``) so both can sit in one run, ``extra`` adds its own entries.
    """
    from pathlib import Path

    from ocp.results.nominal import write_csv, write_json
    from ocp.outputs.report import deviation_units, verdict

    out = Path(out_dir)
    cols = {}
    for arm, q in sim.q.items():
        for kind, values in (("q", q), ("dq", sim.dq[arm])):
            names = nominal.names(f"{kind}.{arm}.")
            cols.update({name: values[:, j] for j, name in enumerate(names)})
    for node, Y in sim.Y.items():
        cols.update({f"Y.{node}.{c}": Y[:, k] for k, c in enumerate(nominal.coords)})
    ok, sentence = verdict(sim.deviation, tolerance)
    info = {"engine": engine, "mode": "stabilized" if sim.stabilized else "open_loop", "stabilized": sim.stabilized,
            "kp": kp, "kd": kd, "torque_points": torque_points,
            "max_deviation": sim.deviation,
            "units": {k: deviation_units(nominal, k) for k in sim.deviation},
            "tolerance": tolerance, "follows_nominal": ok, "verdict": sentence,
            "columns": ["t", *cols], **(extra or {})}
    return {"csv": write_csv(out / f"{stem}.csv", sim.t, cols),
            "json": write_json(out / f"{stem}.json", info)}
