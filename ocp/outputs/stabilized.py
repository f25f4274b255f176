"""The book's locally stabilized nominals: Steps 4a–7a (gripping) and 10a–12a (general motion).

Instead of integrating the elastic system and then the arms, the book drives the locally
stabilized cooperative system with torques known at a few points of each phase:

- **gripping** (Steps 4a–6a): at K instants of the phase (K = 2: its start and end) the elastic
  system is at rest; its statics — Newton's law (217) with zero rates, the prescribed node at its
  pose and the followers' forces at their values then — gives the contact poses and forces,
  inverse kinematics (258) the joints, and (259) with zero rates the torques.  (Book example,
  arm2 at the end of gripping: τ₂ = m₂ g + F_c2 = 12.5·9.81 − 100 = 22.625 N.)
- **motion** (Steps 10a–11a): at K instants of the phase every node is carried rigidly with the
  prescribed node from its end-of-gripping pose (Step 4, (237)); these coordinates, with the
  rigid motion's velocities and accelerations, go into (258); the contact forces are Step 9's:
  the followers' (prescribed, or the coordinated ones of Stage 1) and the leader's from Newton's
  law (115) of the elastic system under the rigid motion's rates, solved for the loaded poses of
  the free nodes (the object at Y⁰₀ + y⁰₀ under leader conditions).  (259) gives the torques.
- **fit** (Step 11a, Step 6a): per phase, a cubic spline through the torque points
  (:class:`scipy.interpolate.CubicSpline`, not-a-knot: C² within the phase; through 2 points it
  is the book's straight line of Step 6a, through 3 a parabola), and the joint reference of the
  local feedback a cubic spline through the points' q, its end slopes the points' q̇ there
  (zero at both ends of gripping, Step 5a);
- **simulate** (Steps 7a, 12a): :func:`ocp.outputs.simulate.simulate` with the joint PD feedback
  ``K_p (q_ref − q) + K_d (q̇_ref − q̇)`` driven by τ(t); the simulated motion read back as a
  nominal of its own (method ``book-stabilized``), checked like every nominal.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.arms import joint_columns
from ocp.arms.pipeline import limited_inverse_kinematics
from ocp.arms.torques import joint_torques, wrench_from_coords
from ocp.errors import ModelError, SolveError
from ocp.model.stage1 import JET
from ocp.model.task import Task
from ocp.outputs.simulate import Simulation, dynamics, simulate
from ocp.results.columns import node_columns
from ocp.results.nominal import Nominal, Status

METHOD = "book-stabilized"


@dataclass(frozen=True)
class PhasePoints:
    """The torque points of one phase (Steps 4a–5a or 10a–11a), arrays over its K instants."""

    name: str
    kind: str
    t: np.ndarray  # (K,) s
    Y: np.ndarray  # (K, size) node poses the arms are put on (statics, or the rigid transfer)
    Y_loaded: np.ndarray  # (K, size) the poses of Newton's law with the forces (statics / quasi-static)
    F: np.ndarray  # (K, n·contacts) contact forces, internal order
    q: dict  # arm -> (K, nq)
    dq: dict
    ddq: dict
    tau: dict


def _solve_rest(task: Task, i: int, t: float, P, dP, ddP, dY, ddY, Y_end, F_end, guess) -> tuple[np.ndarray, np.ndarray]:
    """Newton's law of every node at time ``t`` of phase ``i``, the node rates given (``dY``,
    ``ddY``, generalized), solved for the free nodes' poses; the leader's row is its force.

    Returns the stacked poses and the contact forces (internal order: leader, followers)."""
    m, n, sysm = task.model, task.n, task.system
    pres = task.prescribed
    u = ca.SX.sym("u", n * len(task.unknown))
    parts = [ca.DM(P) if nm == pres else u[n * task.unknown.index(nm):n * task.unknown.index(nm) + n]
             for nm in m.names]
    Y = ca.vertcat(*parts)
    ph = task.phases[i]
    if ph.source == "prescribed":
        values = {nm: ph.forces[nm].signal.evaluate([t])[0] for nm in ph.forces}
        R0 = m.object_rotation(Y[m.slice(sysm.object)])
        Fs = task.prescribed_forces_from(i, values, R0)
    elif ph.source == "coordinated":
        jet = np.concatenate([ph.pose.evaluate([t], r)[0] for r in range(JET)])  # the pole's pose and 4 rates
        Fs = task.coordinated_forces_at(i, ca.DM(Y_end), ca.DM(F_end[n:]), ca.DM(jet), ca.DM(ph.reference))
    else:
        raise ModelError(f"stabilized: phase {ph.name!r} has free follower forces; the torque points need them "
                         "prescribed or coordinated")
    ref = task.reference_at(i, ca.DM(P), ca.DM(dP), ca.DM(ph.reference))
    R = task.balance(Y, ca.DM(dY), ca.DM(ddY), Fs, *ref)
    g = ca.Function("g", [u], [R[task.eq_rows]])
    root = ca.rootfinder("rest", "newton", g, {"abstol": 1e-12, "max_iter": 50, "error_on_fail": False})
    x = np.asarray(root(np.asarray(guess, float)[task.y_index]), float).ravel()
    res = float(np.abs(np.asarray(g(x), float)).max())
    scale = max(1.0, float(np.abs(m.G).max()))
    if not res <= 1e-9 * scale:
        raise SolveError(f"stabilized: Newton's law at t = {t:.4g} s (phase {ph.name!r}) not solved: residual {res:.3g} N")
    Ysol = np.asarray(ca.Function("Y", [u], [Y])(x), float).ravel()
    Rsol = np.asarray(ca.Function("R", [u], [R])(x), float).ravel()
    Fs_num = np.asarray(ca.Function("Fs", [u], [Fs])(x), float).ravel()
    return Ysol, np.concatenate([Rsol[m.slice(sysm.leader)], Fs_num])


def _rigid(task: Task, Y_end: np.ndarray, Ps: np.ndarray) -> ca.Function:
    """``(P, dP, ddP) -> (Y, dY, ddY)``: every node carried rigidly from ``Y_end`` by the motion
    of the prescribed node from ``Ps`` to ``P`` (237), and the rates by the chain rule."""
    m, n, space = task.model, task.n, task.space
    Pv, dP, ddP = (ca.SX.sym(s, n) for s in ("P", "dP", "ddP"))
    Ys = ca.vertcat(*[space.transport(ca.DM(Y_end[m.slice(nm)]), ca.DM(Ps), Pv) for nm in m.names])
    J = ca.jacobian(Ys, Pv)
    dYs = J @ dP
    ddYs = ca.jacobian(dYs, Pv) @ dP + J @ ddP
    return ca.Function("rigid", [Pv, dP, ddP], [Ys, dYs, ddYs])


def torque_points(task: Task, K: int) -> list[PhasePoints]:
    """The torque points of every phase at K equally spaced instants (end points included)."""
    if K < 2:
        raise ValueError(f"torque points: expected at least 2 per phase (the end points), got {K}")
    system, m, space = task.system, task.model, task.space
    zero = np.zeros(m.size)
    Y_end, F_end_nodes = np.asarray(m.Yu, float).ravel(), None  # before any gripping: the unloaded state
    out = []
    for ph in task.phases:
        t = np.linspace(ph.t0, ph.t1, K)
        P, dP, ddP = (ph.pose.evaluate(t, r) for r in range(3))
        rows = []
        rigid = _rigid(task, Y_end, ph.reference) if ph.moving else None
        for k, tk in enumerate(t):
            if ph.moving:  # Step 4: the rigid transfer and its rates; Step 9: the forces
                Yr, dYr, ddYr = (np.asarray(v, float).ravel() for v in rigid(P[k], dP[k], ddP[k]))
                Yl, F = _solve_rest(task, ph.index, tk, P[k], dP[k], ddP[k], dYr, ddYr, Y_end, F_end_nodes, Yr)
                Yk, nu, dnu = Yr, m.twist(Yr, dYr), m.twist_dot(Yr, dYr, ddYr)
            else:  # Steps 3–4a: the statics at rest
                Yl, F = _solve_rest(task, ph.index, tk, P[k], 0 * P[k], 0 * P[k], zero, zero, Y_end, F_end_nodes,
                                    Y_end if k == 0 else rows[-1][1])
                Yk, nu, dnu = Yl, zero, zero
            rows.append((Yk, Yl, np.asarray(nu, float).ravel(), np.asarray(dnu, float).ravel(), F))
        Yk, Yl, nu, dnu, F = (np.array([r[j] for r in rows]) for j in range(5))
        if ph.kind == "gripping":  # the end of gripping: what motion carries
            Y_end, F_end_nodes = Yl[-1], F[-1]
        q, dq, ddq, tau = {}, {}, {}, {}
        for name in system.armed:
            arm, sl = system.arms[name], m.slice(name)
            ik, _ = limited_inverse_kinematics(arm, space.name, t, Yk[:, sl], nu[:, sl], dnu[:, sl])
            q[name], dq[name], ddq[name] = ik.q, ik.dq, ik.ddq
            tau[name] = joint_torques(arm, ik.q, ik.dq, ik.ddq, wrench_from_coords(space, F[:, sl]))
        out.append(PhasePoints(ph.name, ph.kind, t, Yk, Yl, F, q, dq, ddq, tau))
    return out


def fitted(task: Task, points: list[PhasePoints], t: np.ndarray) -> dict:
    """τ(t), q_ref(t) and q̇_ref(t) of every arm on the times ``t``: per phase a C² cubic spline
    through the torque points (Step 11a), and one through their q with the points' q̇ at the
    phase's two ends (zero in gripping, Step 5a).

    Returns ``{"tau"|"q"|"dq": {arm: (len(t), nq)}}``; a time on a phase boundary belongs to the
    phase that ends there."""
    from scipy.interpolate import CubicSpline

    phase = task.phase_of(t)
    out = {k: {a: np.zeros((t.size, task.system.arms[a].nq)) for a in task.system.armed} for k in ("tau", "q", "dq")}
    for i, pts in enumerate(points):
        sel = phase == i
        for a in task.system.armed:
            spline = CubicSpline(pts.t, pts.tau[a], axis=0)
            ends = ((1, pts.dq[a][0]), (1, pts.dq[a][-1]))  # the points' rates at the phase's ends
            ref = CubicSpline(pts.t, pts.q[a], axis=0, bc_type=ends)
            out["tau"][a][sel], out["q"][a][sel], out["dq"][a][sel] = spline(t[sel]), ref(t[sel]), ref(t[sel], 1)
    return out


def _driver(nominal: Nominal, fit: dict) -> Nominal:
    """``nominal`` with its torque and joint columns replaced by the fitted ones: what
    :func:`ocp.outputs.simulate.simulate` drives and feeds back."""
    cols = dict(nominal.columns)
    for kind in ("tau", "q", "dq"):
        for a, arr in fit[kind].items():
            for j, name in enumerate(nominal.names(f"{kind}.{a}.")):
                cols[name] = arr[:, j]
    return dataclasses.replace(nominal, columns=cols)


@dataclass(frozen=True)
class Stabilized:
    """The book's stabilized variant of a nominal: its points, the simulation, the new nominal."""

    points: list
    simulation: Simulation  # deviations against the source nominal
    nominal: Nominal  # the stabilized motion (method ``book-stabilized``)
    source_method: str = ""  # the method of the nominal it was built from


def stabilized(task: Task, nominal: Nominal, K: int, kp: float, kd: float) -> Stabilized:
    """Steps 4a–7a and 10a–12a on ``task`` (the source ``nominal`` gives the grid and initial state).

    Raises
    ------
    ModelError, SolveError
        A phase without follower forces to use; Newton's law at a point not solved; the
        simulation failing.
    """
    from ocp.results.acceptance import checked

    system = task.system
    points = torque_points(task, K)
    fit = fitted(task, points, nominal.t)
    sim = simulate(system, _driver(nominal, fit), kp=kp, kd=kd)
    dev = dict(sim.deviation)
    for a in sim.q:  # against the source nominal's joints, not the fitted reference
        dev[f"q.{a}"] = float(np.abs(sim.q[a] - np.column_stack([nominal[c] for c in nominal.names(f"q.{a}.")])).max())
    sim = dataclasses.replace(sim, deviation=dev)
    dyn = dynamics(system)
    N = nominal.t.size
    xdot, Y, nu, dnu, F = (np.asarray(v, float).T for v in dyn.map(N)(sim.x.T, sim.tau.T))
    cols, units = node_columns(system, Y, nu, dnu, F[:, :system.n * len(system.contacts)])
    nq_all, k = sim.tau.shape[1], 0
    for a in system.contacts:
        arm = system.arms[a]
        c, u = joint_columns(arm, sim.q[a], sim.dq[a], xdot[:, nq_all + k:nq_all + k + arm.nq], sim.tau[:, k:k + arm.nq])
        cols.update(c)
        units.update(u)
        k += arm.nq
    meta = dataclasses.replace(
        nominal.meta, method=METHOD, status=Status.SOLVED, iterations=None, mesh={},
        residuals={f"stabilized_deviation.{k}": v for k, v in dev.items()},
        messages=((f"the book's locally stabilized motion (Steps 4a–7a, 10a–12a): torques at {K} points per phase, "
                   f"a cubic spline through them, joint feedback kp = {kp:g}, kd = {kd:g}, simulated from the "
                   f"{nominal.meta.method} nominal's initial state"),))
    out = Nominal(t=nominal.t, columns=cols, units=units, phases=nominal.phases, space=nominal.space,
                  nodes=nominal.nodes, contacts=nominal.contacts, meta=meta)
    return Stabilized(points, sim, checked(task, out, METHOD, joints=False), nominal.meta.method)
