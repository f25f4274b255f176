"""The joint nominal's first-order change under a change of the node nominal (IK and torques linearized).

The IK (258) defines the joint unknowns X (q, plus the posture rule's multipliers λ for a
redundant arm) by ``G(X, Y) = 0`` (:mod:`ocp.arms.ik`), their rates by ``Gx Ẋ = b(ν)`` and
their accelerations by ``Gx Ẍ + C(X, Ẋ) = b(ν̇)``.  Differentiating these three at the solution
along a change (δY, δν, δν̇) of the node's pose, twist and twist rate gives

    Gx δX = −G_Y δY,
    Gx δẊ = b(δν) − ∂(Gx Ẋ)/∂X δX,
    Gx δẌ = b(δν̇) − ∂(Gx Ẍ + C)/∂X δX − ∂C/∂Ẋ δẊ,

and the torques (259) ``τ(q, q̇, q̈, F)`` change by their Jacobian-vector product along
(δq, δq̇, δq̈, δF).  Every derivative is CasADi's, of the same Functions the IK and the torques
use.  Valid where the IK's equations hold: a sample where a joint limit shaped the solution
(the QP IK near a limit) is refused by name.
"""
from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..space import Space
from .ik import _kit, _task_rates, as_space, ik_states
from .model import Arm, batch


@functools.lru_cache(maxsize=64)
def _tangent(arm: Arm, space: Space) -> tuple[ca.Function, ca.Function]:
    """(residual(X, Y) -> G, tangent(X, Xd, Xdd, Y, F6, δY, δb_v, δb_a, δF6) -> (δq, δdq, δddq, δτ))."""
    kit, nq = _kit(arm, space), arm.nq
    nx = nq + (kit.U.shape[1] if kit.redundant else 0)
    X, Xd, Xdd = (ca.SX.sym(nm, nx) for nm in ("X", "Xd", "Xdd"))
    Y, dY = ca.SX.sym("Y", space.n), ca.SX.sym("dY", space.n)
    bv, ba = ca.SX.sym("bv", nx), ca.SX.sym("ba", nx)
    F6, dF6 = ca.SX.sym("F", 6), ca.SX.sym("dF", 6)
    q = X[:nq]
    e_r = kit.error_r(q, Y)
    G = ca.vertcat(q - ca.DM(arm.q_reference) + kit.jac_r(q).T @ X[nq:], e_r) if kit.redundant else e_r
    Gx, C = kit.rates(X, Xd)
    dX = -ca.solve(Gx, ca.jtimes(G, Y, dY))
    dXd = ca.solve(Gx, bv - ca.jtimes(Gx @ Xd, X, dX))
    acc = Gx @ Xdd + C
    dXdd = ca.solve(Gx, ba - ca.jtimes(acc, X, dX) - ca.jtimes(C, Xd, dXd))
    dq, ddq_, dddq = dX[:nq], dXd[:nq], dXdd[:nq]
    tau = arm.torque(q, Xd[:nq], Xdd[:nq], F6)
    dtau = ca.jtimes(tau, ca.vertcat(q, Xd[:nq], Xdd[:nq], F6), ca.vertcat(dq, ddq_, dddq, dF6))
    residual = ca.Function("ik_equations", [X, Y], [G])
    tangent = ca.Function("joint_tangent", [X, Xd, Xdd, Y, F6, dY, bv, ba, dF6], [dq, ddq_, dddq, dtau],
                          ["X", "Xd", "Xdd", "Y", "F", "dY", "bv", "ba", "dF"], ["dq", "ddq", "dddq", "dtau"])
    return residual, tangent


def joint_tangents(arm: Arm, space: str | Space, t, q, Y, dY, ddY, F6, dYs, dnus, ddnus, dF6s, tol: float = 1e-7):
    """Changes of q, q̇, q̈ and τ along each direction of the node nominal.

    Parameters
    ----------
    arm : Arm
    space : str or Space
    t : (N,) array
        Times (s), for messages.
    q : (N, nq) array
        The IK's joint positions at the nominal.
    Y, dY, ddY : (N, n) arrays
        The node's pose, twist and twist rate (the nominal's columns).
    F6 : (N, 6) array
        The contact's world wrench (:func:`ocp.arms.torques.wrench_from_coords`).
    dYs, dnus, ddnus : (k, N, n) arrays
        Their changes along k directions; ``dF6s`` (k, N, 6) the wrench's.

    Returns
    -------
    tuple of four (k, N, nq) arrays
        δq, δq̇, δq̈, δτ.

    Raises
    ------
    ModelError
        When the IK's equations do not hold at the nominal's q (a joint limit shaped it).
    """
    space = as_space(space)
    kit = _kit(arm, space)
    residual, tangent = _tangent(arm, space)
    X, Xd, Xdd = ik_states(arm, space, q, dY, ddY)
    (G,) = batch(residual, X, Y)
    bad = np.flatnonzero(np.max(np.abs(G), axis=1) > tol)
    if bad.size:
        raise ModelError(f"arm {arm.name!r}: its joints at t = {t[bad[0]]:.6g} s are not the IK's solution "
                         f"(|G| = {np.max(np.abs(G[bad[0]])):.3g}; a joint limit shaped them), so they have no "
                         "first-order sensitivity through the IK")
    k, N = dYs.shape[0], q.shape[0]
    nx = X.shape[1]

    def b(rates):  # right-hand sides of the rate equations along a direction
        r = _task_rates(space, rates) @ kit.U
        return np.hstack([np.zeros((N, nx - r.shape[1])), r])

    out = [np.zeros((k, N, arm.nq)) for _ in range(4)]
    T = tangent.map(N)
    for j in range(k):
        res = T(X.T, Xd.T, Xdd.T, Y.T, F6.T, dYs[j].T, b(dnus[j]).T, b(ddnus[j]).T, dF6s[j].T)
        for o, r in zip(out, res):
            o[j] = np.asarray(r).T
    return tuple(out)
