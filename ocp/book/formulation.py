"""The nominal equations of one phase, as a semi-explicit DAE in the unknown nodes.

With object conditions (5.4.1/5.4.3) the object pose is prescribed and the contacts are
unknown; with leader conditions (5.4.2/5.4.4) the leader pose is prescribed and the followers
and the object are unknown.  The equations are Newton's law of each follower (its contact force
prescribed) and of the object — for object conditions that row is the object-MC constraint,
(241) without damping, (243) with damping, and it determines the leader.  The leader's contact
force then follows from the leader's own row.

Each unknown node has an order: 2 if it has mass (its equation holds its acceleration), 1 if
massless with damping (its velocity), 0 if massless without damping (algebraic).  The DAE is

    x = (Y_2, dY_2, Y_1)          differential states
    z = (Y_0, dY_1, ddY_2)        algebraic unknowns, g(t, x, z) = 0  (n·m equations)
    ẋ = (dY_2, ddY_2, dY_1)       (pure selection from x and z)

so it is index one whenever ∂g/∂z is nonsingular (checked at load: D_cv, c_v).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..elastic import ElasticModel, rotate_wrench
from ..rotations import matrix_to_rotvec, planar_matrix, rotvec_to_matrix
from ..trajectory import FollowerForce


def transport(space: str, Y, P_from, P_to):
    """Rigid transfer of a node pose ``Y`` by the motion that takes ``P_from`` to ``P_to`` (237).

    The pole is the prescribed node; positions rotate about it, orientations compose (spatial)
    or add (planar).
    """
    if space == "line":
        return Y + (P_to - P_from)
    if space == "planar":
        a = P_to[2] - P_from[2]
        return ca.vertcat(P_to[0:2] + planar_matrix(a) @ (Y[0:2] - P_from[0:2]), Y[2] + a)
    Rr = rotvec_to_matrix(P_to[3:6]) @ rotvec_to_matrix(P_from[3:6]).T
    return ca.vertcat(P_to[0:3] + Rr @ (Y[0:3] - P_from[0:3]), matrix_to_rotvec(Rr @ rotvec_to_matrix(Y[3:6])))


def reference_rotation(space: str, P_from, P_to):
    if space == "planar":
        return planar_matrix(P_to[2] - P_from[2])
    if space == "spatial":
        return rotvec_to_matrix(P_to[3:6]) @ rotvec_to_matrix(P_from[3:6]).T
    return ca.DM(1)


@dataclass
class PhaseDAE:
    """CasADi Functions of one phase (see the module docstring for x, z, g)."""

    order: dict  # node -> 0, 1 or 2
    unknown: tuple
    x_parts: list  # [(node, "Y"|"dY", 2|1)]
    z_parts: list  # [(node, "Y"|"dY"|"ddY", order)]
    g: ca.Function  # (t, x, z) -> g
    ode: ca.Function  # (t, x, z) -> xdot
    full: ca.Function  # (t, x, z) -> (Y, dY, ddY, Fc) of all nodes, Fc of the contacts
    nx: int
    nz: int


def node_orders(model: ElasticModel) -> dict:
    spec = model.spec
    orders = {}
    for name in model.names:
        is_object = name == spec.object.name
        if spec.conditions == "object" and is_object or spec.conditions == "leader" and name == spec.leader:
            continue
        mass = spec.object.mass if is_object else spec.contact(name).mass
        if spec.conditions == "object" and name == spec.leader:
            orders[name] = 1 if spec.damping else 0  # the leader's own mass only enters its force
        elif mass > 0:
            orders[name] = 2
        else:
            orders[name] = 1 if spec.damping else 0
    return orders


def build_phase(model: ElasticModel, pose, forces, ref_start, ref_active: bool) -> PhaseDAE:
    """Symbolic DAE of one phase.

    Parameters
    ----------
    pose : Signal
        Prescribed pose of the object or the leader.
    forces : dict follower -> FollowerForce, or a dict follower -> callable(t) -> SX world force
        (coordinated forces from :func:`coordinated_forces`).
    ref_start : array (n,)
        Pose of the prescribed node at the end of gripping (start of the moving unloaded state).
    ref_active : bool
        False in gripping: the unloaded state is immobile (reference = identity).
    """
    spec, n, space = model.spec, model.n, model.space
    orders = node_orders(model)
    unknown = tuple(orders)
    pres = spec.object.name if spec.conditions == "object" else spec.leader
    t = ca.SX.sym("t")
    sym = {nm: {k: ca.SX.sym(f"{k}_{nm}", n) for k in ("Y", "dY", "ddY")} for nm in unknown}
    Yp = [pose.symbolic(t, k) for k in range(3)]
    parts = {"Y": [], "dY": [], "ddY": []}
    for nm in model.names:
        for k, kind in enumerate(("Y", "dY", "ddY")):
            parts[kind].append(Yp[k] if nm == pres else sym[nm][kind])
    Y, dY, ddY = (ca.vertcat(*parts[k]) for k in ("Y", "dY", "ddY"))
    nu = model.twist(Y, dY)
    dnu = model.twist_dot(Y, dY, ddY)
    if ref_active:
        P, dP = Yp[0], Yp[1]
    else:
        P, dP = ca.DM(ref_start), ca.DM.zeros(n)
    Ps = ca.DM(ref_start)
    Y0 = Y[model.slice(spec.object.name)]
    R0 = model.object_rotation(Y0)
    Fc = []
    for nm in model.names[:-1]:
        if nm == spec.leader:
            Fc.append(ca.SX.zeros(n))
        else:
            f = forces[nm]
            if isinstance(f, FollowerForce):
                w = f.signal.symbolic(t, 0)
                Fc.append(rotate_wrench(space, R0, w) if f.frame == "object" else w)
            else:
                Fc.append(f(t))
    Fc = ca.vertcat(*Fc)
    R = model.inertial(Y, nu, dnu) + model.elastic(Y, P, Ps) - model.G - ca.vertcat(Fc, ca.DM.zeros(n))
    if spec.damping:
        R = R + model.damping(Y, nu, P, Ps, dP)
    rows = [nm for nm in model.names if nm != spec.leader]  # followers' rows and the object's
    g = ca.vertcat(*[R[model.slice(nm)] for nm in rows])
    lead = model.slice(spec.leader)
    F_leader = R[lead]  # with Fc_v = 0 in R, the leader's row is its required contact force
    Fc_full = ca.vertcat(*[F_leader if nm == spec.leader else Fc[model.slice(nm)] for nm in model.names[:-1]])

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
    ins = [t, x, z, zd, zdd]
    names_in = ["t", "x", "z", "zdot", "zddot"]
    return PhaseDAE(
        order=orders, unknown=unknown, x_parts=x_parts, z_parts=z_parts,
        g=ca.Function("phase_equations", [t, x, z], [g], ["t", "x", "z"], ["g"]),
        ode=ca.Function("phase_ode", [t, x, z], [xdot], ["t", "x", "z"], ["xdot"]),
        full=ca.Function("phase_nodes", ins, outs, names_in, ["Y", "dY", "ddY", "Fc"]),
        nx=x.shape[0], nz=z.shape[0],
    )


def coordinated_forces(model: ElasticModel, pose, ref_start, Y_end, F_end):
    """Follower forces of Stage 1 of the general motion (5.4.3 Steps 4–9, (237), (238), (244)).

    The end-of-gripping loaded state is carried rigidly with the prescribed node; each
    follower's elastic force rotates with it (238), gravity keeps its direction (the (I − A_rᵀ)G
    correction), and the follower node's own inertial force of that rigid motion is added
    (244).  Returns follower -> callable(t) -> world wrench.
    """
    spec, n, space = model.spec, model.n, model.space
    out = {}
    for s in spec.followers:
        sl = model.slice(s)
        Fe_end = F_end[s] + model.G[sl]  # elastic + damping force at the end of gripping (statics)

        def force(t, s=s, sl=sl, Fe_end=Fe_end):
            P = pose.symbolic(t, 0)
            Ys = transport(space, ca.DM(Y_end[s]), ca.DM(ref_start), P)
            dYs = ca.jacobian(Ys, t)
            ddYs = ca.jacobian(dYs, t)
            Rr = reference_rotation(space, ca.DM(ref_start), P)
            Yall = ca.DM(model.Yu)  # only node s carries mass terms here; others are placeholders
            Yfull = ca.vertcat(*[Ys if nm == s else Yall[model.slice(nm)] for nm in model.names])
            dYfull = ca.vertcat(*[dYs if nm == s else ca.DM.zeros(n) for nm in model.names])
            ddYfull = ca.vertcat(*[ddYs if nm == s else ca.DM.zeros(n) for nm in model.names])
            Fi = model.inertial(Yfull, model.twist(Yfull, dYfull), model.twist_dot(Yfull, dYfull, ddYfull))[sl]
            return Fi + rotate_wrench(space, Rr, ca.DM(Fe_end)) - model.G[sl]

        out[s] = force
    return out


def total_derivatives(dae: PhaseDAE):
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
