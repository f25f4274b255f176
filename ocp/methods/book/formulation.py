"""The nominal equations of one phase of the :class:`~ocp.model.task.Task`, as a semi-explicit DAE.

With object conditions (5.4.1/5.4.3) the object pose is prescribed and the contacts are
unknown; with leader conditions (5.4.2/5.4.4) the leader pose is prescribed and the followers
and the object are unknown.  The equations are Newton's law of each follower (its contact force
prescribed) and of the object — for object conditions that row is the object-MC constraint,
(241) without damping, (243) with damping, and it determines the leader.  The leader's contact
force then follows from the leader's own row.

Each unknown node has the order the task gives its coordinates (:attr:`ocp.model.task.Task.order`):
2 if its row holds its inertia (its acceleration), 1 if damping couples its velocity into the
equations, 0 otherwise (algebraic).  The DAE is

    x = (Y_2, dY_2, Y_1)          differential states
    z = (Y_0, dY_1, ddY_2)        algebraic unknowns, g(t, x, z) = 0  (n·m equations)
    ẋ = (dY_2, ddY_2, dY_1)       (pure selection from x and z)

so it is index one whenever ∂g/∂z is nonsingular (checked at load: D_cv, c_v).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.model.pins import leader_wrench
from ocp.model.task import Task


@dataclass
class PhaseEquations:
    """CasADi Functions of one phase (see the module docstring for x, z, g)."""

    order: dict  # node -> 0, 1 or 2
    unknown: tuple
    x_parts: list  # [(node, "Y"|"dY", 2|1)]
    z_parts: list  # [(node, "Y"|"dY"|"ddY", order)]
    g: ca.Function  # (t, x, z) -> g
    static: ca.Function  # (t, x, z) -> g with the pins on the positions themselves (the start statics)
    ode: ca.Function  # (t, x, z) -> xdot
    full: ca.Function  # (t, x, z) -> (Y, dY, ddY, Fc) of all nodes, Fc of the contacts
    nx: int
    nz: int


def build_phase(task: Task, i: int, grip_end: tuple[dict, dict] | None = None,
                p: ca.SX | None = None, theta: ca.SX | None = None) -> PhaseEquations:
    """Symbolic DAE of phase ``i`` of the task.

    Parameters
    ----------
    task : Task
    i : int
        Phase index.
    grip_end : (Y_end, F_end), optional
        The end-of-gripping loaded state (every node -> pose; every follower -> world force, N)
        that Stage 1 carries: needed when the phase's forces are coordinated (numbers, or symbols in ``p``).
    p : casadi.SX, optional
        With a task on a parametric model: the parameter column of the DAE (it holds
        ``theta`` and any symbols of ``grip_end``); every Function then takes it as a trailing
        input ``p``, and the phase is written in ``theta`` (:class:`~ocp.model.task.Task` keywords).
    theta : casadi.SX, optional
        The model parameters' part of ``p`` (required with ``p``).
    """
    model, system, ph = task.model, task.system, task.phases[i]
    n = model.n
    orders = task.node_order()
    unknown = tuple(orders)
    pres = task.prescribed
    t = ca.SX.sym("t")
    sym = {nm: {k: ca.SX.sym(f"{k}_{nm}", n) for k in ("Y", "dY", "ddY")} for nm in unknown}
    Yp = [ph.pose.symbolic(t, k) if p is None else ph.pose.parametric(t, k, theta) for k in range(3)]
    parts = {"Y": [], "dY": [], "ddY": []}
    for nm in model.names:
        for k, kind in enumerate(("Y", "dY", "ddY")):
            parts[kind].append(Yp[k] if nm == pres else sym[nm][kind])
    Y, dY, ddY = (ca.vertcat(*parts[k]) for k in ("Y", "dY", "ddY"))
    P, Ps, dP = task.reference(i, t) if p is None else task.reference_parametric(i, t, theta)
    R0 = model.object_rotation(Y[model.slice(system.object)])
    if ph.source == "coordinated":
        if grip_end is None:
            raise ValueError(f"phase {ph.name!r}: coordinated forces need the end-of-gripping state")
        Y_end, F_end = grip_end
        Fs = task.coordinated_forces(i, t, ca.vertcat(*[_column(Y_end[nm]) for nm in model.names]),
                                     ca.vertcat(*[_column(F_end[s]) for s in system.followers]), theta=theta)
    else:
        Fs = task.prescribed_forces(i, t, R0, theta=theta)
    rows = task.rows_of[i]
    Fs = rows.unforced(Fs, n)
    R = task.balance(Y, dY, ddY, Fs, P, Ps, dP, theta=theta)
    # followers' rows and the object's (or pins, ocp.model.pins), and the contacts' forces: with the
    # leader's force (a pinned coordinate's) left out, its row is that force
    g, g_static = _equations(task, i, t, R, (Y, dY, ddY), theta, R0)
    Fc_full = task.contact_forces(i, R, Fs)

    x_parts = [(nm, "Y", 2) for nm in unknown if orders[nm] == 2] + [(nm, "dY", 2) for nm in unknown if orders[nm] == 2] \
        + [(nm, "Y", 1) for nm in unknown if orders[nm] == 1]
    z_parts = [(nm, "Y", 0) for nm in unknown if orders[nm] == 0] + [(nm, "dY", 1) for nm in unknown if orders[nm] == 1] \
        + [(nm, "ddY", 2) for nm in unknown if orders[nm] == 2]
    x = ca.vertcat(*[sym[nm][k] for nm, k, _ in x_parts]) if x_parts else ca.SX(0, 1)
    z = ca.vertcat(*[sym[nm][k] for nm, k, _ in z_parts])
    # ẋ: the rate of each state part (Y -> dY, dY -> ddY)
    xdot = ca.vertcat(*[sym[nm]["dY" if k == "Y" else "ddY"] for nm, k, _ in x_parts]) if x_parts else ca.SX(0, 1)
    # quantities not in x or z (dY/ddY of order-0 nodes, ddY of order-1 nodes) must not enter g
    free = [sym[nm]["dY"] for nm in unknown if orders[nm] == 0] + [sym[nm]["ddY"] for nm in unknown if orders[nm] < 2]
    for f in free:
        if ca.depends_on(g, f):
            raise RuntimeError(f"internal: phase equations depend on {f}, which the DAE does not carry")
    # outputs: every node's Y, dY, ddY as functions of (t, x, z, zdot, zddot)
    zd, zdd = ca.SX.sym("zdot", z.shape[0]), ca.SX.sym("zddot", z.shape[0])
    subs_from, subs_to = [], []
    for i, (nm, k, o) in enumerate(z_parts):
        sl = slice(n * i, n * i + n)
        if o == 0:
            subs_from += [sym[nm]["dY"], sym[nm]["ddY"]]
            subs_to += [zd[sl], zdd[sl]]
        elif o == 1:
            subs_from.append(sym[nm]["ddY"])
            subs_to.append(zd[sl])
    outs = [ca.substitute([Y, dY, ddY, Fc_full], subs_from, subs_to) if subs_from else [Y, dY, ddY, Fc_full]][0]
    extra, extra_names = ([], []) if p is None else ([p], ["p"])
    ins = [t, x, z, zd, zdd, *extra]
    names_in = ["t", "x", "z", "zdot", "zddot", *extra_names]
    return PhaseEquations(
        order=orders, unknown=unknown, x_parts=x_parts, z_parts=z_parts,
        g=ca.Function("phase_equations", [t, x, z, *extra], [g], ["t", "x", "z", *extra_names], ["g"]),
        static=ca.Function("phase_statics", [t, x, z, *extra], [g_static], ["t", "x", "z", *extra_names], ["g"]),
        ode=ca.Function("phase_ode", [t, x, z, *extra], [xdot], ["t", "x", "z", *extra_names], ["xdot"]),
        full=ca.Function("phase_nodes", ins, outs, names_in, ["Y", "dY", "ddY", "Fc"]),
        nx=x.shape[0], nz=z.shape[0],
    )


def _equations(task: Task, i: int, t, R, levels, theta, R0):
    """(g, g at rest): the phase's equation rows, a pinned coordinate's pin at the level of its
    differential order (``Y``, ``dY`` or ``ddY`` minus the target's rate: the row the DAE can
    solve for its algebraic unknown) and, for the start statics, on the positions themselves."""
    rows = task.rows_of[i]
    if rows.plain:
        g = R[task.eq_rows.tolist()]
        return g, g
    order = dict(zip(task.y_index.tolist(), task.order.tolist()))
    X = [task.targets(i, t, k, theta) for k in range(3)]
    E = ca.SX.zeros(task.model.size)
    for gi in rows.pinned:
        k = order[gi]
        E[gi] = levels[k][gi] - X[k][gi]
    FL = None
    if rows.leader_forced:
        sig = task.phases[i].forces[task.system.leader].signal
        FL = leader_wrench(task, i, sig.symbolic(t, 0) if theta is None else sig.parametric(t, 0, theta), R0)
    return rows.equations(R, E, FL), rows.equations(R, levels[0] - X[0], FL)


def _column(v):
    """A state of the end of gripping as a CasADi column (numbers, or symbols of ``p``)."""
    return v if isinstance(v, (ca.SX, ca.MX)) else ca.DM(v)


def total_derivatives(dae: PhaseEquations):
    """Functions giving zdot and zddot along the solution (implicit-function theorem).

    d/dt g(t, x, z) = 0  gives  g_z ż = −(g_t + g_x ẋ);  the second derivative along the
    direction w = (1, ẋ, ż) gives  g_z z̈ = −(D²g[w, w] + g_x ẍ),  ẍ = Df[w].
    """
    t, x, z = ca.SX.sym("t"), ca.SX.sym("x", dae.nx), ca.SX.sym("z", dae.nz)
    g = dae.g(t, x, z)
    f = dae.ode(t, x, z)
    s = ca.vertcat(t, x, z)
    zd = ca.SX.sym("zd", dae.nz)
    w = ca.vertcat(1, f, zd)
    gz = ca.jacobian(g, z)
    rhs1 = ca.jtimes(g, s, ca.vertcat(1, f, ca.DM.zeros(dae.nz)))
    # jtimes(Dg, s, w) = (g_ss w) w + g_x ẍ  (w depends on s through f; ż enters as a constant)
    rhs2 = ca.jtimes(ca.jtimes(g, s, w), s, w)
    return (
        ca.Function("dz_terms", [t, x, z], [gz, rhs1], ["t", "x", "z"], ["gz", "rhs"]),
        ca.Function("ddz_terms", [t, x, z, zd], [rhs2], ["t", "x", "z", "zd"], ["rhs"]),
    )


def solve_rates(gz: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched ``−gz⁻¹ rhs`` for (N, m, m) and (N, m)."""
    return -np.linalg.solve(gz, rhs[..., None])[..., 0]
