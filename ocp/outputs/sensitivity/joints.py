"""Joint-level derivatives of a nominal: from d(node columns)/dθ to d(q, dq, ddq, tau)/dθ.

Shared by every method: given a nominal with joints and the derivatives of its contact nodes'
columns (``Y``, ``dY``, ``ddY``: poses, twists and twist rates) and contact forces ``F`` in
parameters θ, this gives the derivatives of every arm's joint columns, by the implicit-function
theorem on the arm's own inverse kinematics (258) and the chain rule through its torques (259):

- ``q`` solves the IK equations ``G(x, Y) = 0`` (the movable task rows of the pose error; with
  a redundant arm, the nearest-to-reference KKT system, x = (q, λ)): ``dx = −G_x⁻¹ G_Y dY``,
  which is ``dq = J⁺ dY`` for a square task;
- ``dq``, ``ddq`` solve the IK's linear rate equations ``G_x ẋ = v``, ``G_x ẍ = a − C(x, ẋ)``:
  the same theorem on those;
- ``tau = RNEA(q, dq, ddq, F)`` through the Pinocchio bridge: its Jacobian; the gravity, when
  it is a parameter, also acts on the arm's own links: RNEA is linear in it, so its direct term
  is the static torque ``RNEA(q, 0, 0)`` of the arm under a unit gravity.

All Jacobians are CasADi's, of the arm's own IK Functions (:mod:`ocp.arms.ik`) and the bridge's
SX graphs; none is a finite difference.  The IK is the unconstrained one: where a nominal's
joints sit on a joint limit (its QP IK), the derivative is that of the IK without the limit.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.arms import ik_kit
from ocp.arms.model import batch
from ocp.core.space import Space
from ocp.model.system import System
from ocp.spec.parameters import Parameters

KINDS = ("q", "dq", "ddq", "tau")


def joint_sensitivities(system: System, nominal, node_derivatives: dict[str, np.ndarray],
                        theta: Parameters | None = None) -> dict[str, np.ndarray]:
    """Derivatives of the joint columns of ``nominal`` in parameters θ.

    Parameters
    ----------
    system : System
        The nominal's system (its arms and space, :func:`ocp.pipeline.system_of`).
    nominal : Nominal
        With joint columns (``q.<arm>.<joint>`` ...), as :func:`ocp.pipeline.solve` writes them.
    node_derivatives : dict of str to array, shape (M, P)
        ``d(column)/dθ`` of at least the arms' contacts' ``Y``, ``dY``, ``ddY`` and ``F``
        columns (e.g. :func:`ocp.methods.book.sensitivity.book_sensitivities`).
    theta : Parameters, optional
        The parameters, needed when ``gravity`` is one of them (it also acts on the arms).

    Returns
    -------
    dict of str to numpy.ndarray, shape (M, P)
        ``d(q|dq|ddq|tau.<arm>.<joint>)/dθ``, for every contact with an arm.
    """
    space = system.space
    out = {}
    for name in system.armed:
        arm = system.arms[name]
        d = _arm_derivatives(arm, space, nominal, name, node_derivatives)
        if theta is not None and "gravity" in theta.paths:
            q = np.column_stack([nominal.columns[f"q.{arm.name}.{jn}"] for jn in arm.joint_names])
            (static,) = batch(_unit_gravity_rnea(arm), q, np.zeros_like(q), np.zeros_like(q))
            j = theta.paths.index("gravity")
            for k, jn in enumerate(arm.joint_names):
                d[f"tau.{arm.name}.{jn}"][:, j] += static[:, k]
        out.update(d)
    return out


def _unit_gravity_rnea(arm) -> ca.Function:
    """``(q, dq, ddq) -> tau`` of ``arm`` under a unit gravity along −z (m/s²): the bridge's RNEA
    of the arm's own URDF and tool frame, gravity in its root frame (as :func:`ocp.arms.load_arm`
    writes it)."""
    from ocp.arms.bridge import build_functions

    g_root = arm.base_rotation.T @ np.array([0.0, 0.0, -1.0])
    f = build_functions(arm.urdf.text(), arm.bridge.frame, tuple(g_root))
    q, dq, ddq = (ca.SX.sym(k, arm.nq) for k in ("q", "dq", "ddq"))
    return ca.Function(f"{arm.name}_rnea", [q, dq, ddq], [f.rnea(q, dq, ddq)], ["q", "dq", "ddq"], ["tau"])


def _arm_derivatives(arm, space: Space, nominal, contact: str, node_derivatives: dict) -> dict:
    n, nq, N = space.n, arm.nq, nominal.t.size
    names = {k: [f"{k}.{arm.name}.{j}" for j in arm.joint_names] for k in KINDS}
    q = np.column_stack([nominal.columns[c] for c in names["q"]])
    blocks = [nominal.block(k, contact) for k in ("Y", "dY", "ddY", "F")]
    seeds = np.concatenate([np.stack([node_derivatives[f"{k}.{contact}.{c}"] for c in space.coords], axis=1)
                            for k in ("Y", "dY", "ddY", "F")], axis=1)  # (M, 4n, P)
    jac = _joint_jacobian(arm, space)
    kit = ik_kit(arm, space)
    x0 = q if not kit.redundant else np.hstack([q, _multipliers(kit, arm, q)])
    J = np.asarray(jac.map(N)(x0.T, *[b.T for b in blocks]))  # (4 nq, N * 4n)
    J = J.reshape(4 * nq, N, 4 * n).transpose(1, 0, 2)
    d = np.einsum("nij,njk->nik", J, seeds)
    return {name: d[:, k * nq + j] for k, kind in enumerate(KINDS) for j, name in enumerate(names[kind])}


def _multipliers(kit, arm, q: np.ndarray) -> np.ndarray:
    """KKT multipliers of the redundant IK at its solutions q (least squares of its stationarity)."""
    q_ref = arm.q_reference
    out = []
    for qk in q:
        J = np.asarray(kit.jac_r(qk))
        out.append(np.linalg.lstsq(J.T, -(qk - q_ref), rcond=None)[0])
    return np.asarray(out)


def _joint_jacobian(arm, space: Space) -> ca.Function:
    """``(x0, Y, nu, dnu, F) -> ∂(q, dq, ddq, tau)/∂(Y, nu, dnu, F)`` at one sample (x0: the IK's solution)."""
    kit = ik_kit(arm, space)
    n, nq = space.n, arm.nq
    nx = nq + (kit.U.shape[1] if kit.redundant else 0)
    x0 = ca.MX.sym("x0", nx)
    Y, V, A, F = (ca.MX.sym(k, n) for k in ("Y", "nu", "dnu", "F"))
    params = ca.vertcat(Y, ca.DM(arm.q_reference)) if kit.redundant else Y
    x = kit.solve(x0, params)
    U = ca.DM(kit.U)
    fixed = ca.DM.zeros(len(space.fixed_rows))
    pad = ca.DM.zeros(nx - kit.U.shape[1])

    def task(rates):
        r = U.T @ ca.vertcat(rates, fixed)
        return ca.vertcat(pad, r) if kit.redundant else r

    Gx, _ = kit.rates(x, ca.DM.zeros(nx))
    xd = ca.solve(Gx, task(V))
    _, C = kit.rates(x, xd)
    xdd = ca.solve(Gx, task(A) - C)
    qs, dqs, ddqs = x[:nq], xd[:nq], xdd[:nq]
    tau = arm.torque(qs, dqs, ddqs, space.embed6(F))
    out = ca.vertcat(qs, dqs, ddqs, tau)
    inp = ca.vertcat(Y, V, A, F)
    return ca.Function(f"{arm.name}_joint_jacobian", [x0, Y, V, A, F], [ca.jacobian(out, inp)],
                       ["x0", "Y", "nu", "dnu", "F"], ["J"])


def with_joint_derivatives(system: System, nominal, columns: dict, units: dict, theta) -> tuple[dict, dict]:
    """The derivative columns ``columns`` (their ``units``) of a nominal with joints
    (:func:`ocp.pipeline.add_joints`), extended by every arm's ``q``, ``dq``, ``ddq``, ``tau``
    (:func:`joint_sensitivities`)."""
    joints = joint_sensitivities(system, nominal, columns, theta)
    return {**columns, **joints}, {**units, **{c: nominal.units[c] for c in joints}}
