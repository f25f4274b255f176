"""The statics of a nonlinear elastic element: Newton on the model's elastic equations.

The book's statics (217)–(230) solve ``K y = F_e`` with the stiffness of the unloaded state
(:mod:`ocp.methods.book.statics`); that is the statics only while the element's potential is
quadratic (:attr:`ocp.elements.base.Element.linear`).  For any other element the same choice of
knowns — per node its displacement and/or its elastic force — is solved on the model itself,

    F_e,j(Y) = F_j   for every node j whose force is known,

for the poses of the nodes whose displacement is not, by Newton's method with a backtracking
line search, started from the linear statics (which also checks the choice of knowns: too many,
too few, or a rigid motion left free).  The unknown forces are then ``F_e(Y)`` at the solution.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.errors import ModelError
from ocp.methods.book.statics import Statics, solve_statics
from ocp.model.elastic import ElasticModel

_MAX_ITER = 50
_TOL = 1e-12  # residual, relative to the largest known force (at least 1 N)


def newton_statics(model: ElasticModel, known_y: dict, known_F: dict) -> Statics:
    """Solve the elastic statics ``F_e(Y) = F`` of ``model`` for the unknown parts.

    Parameters
    ----------
    model : ElasticModel
    known_y, known_F : dict name -> array (n,)
        Given displacements (twist increments from the unloaded pose: m, rad) and elastic forces
        (N, N·m), as for :func:`ocp.methods.book.statics.solve_statics`.

    Returns
    -------
    Statics
        Every node's displacement from its unloaded pose (twist increments) and elastic force.
        The reference of the unloaded state is at rest (statics: ``P = Ps``).

    Raises
    ------
    ModelError
        The checks of :func:`~ocp.methods.book.statics.solve_statics`; Newton not converging.
    """
    n, names, space = model.n, tuple(model.names), model.space
    start = solve_statics(model.K, names, n, known_y, known_F)
    unloaded = {nm: model.Yu[model.slice(nm)] for nm in names}
    free = [nm for nm in names if nm not in known_y]
    rows = [nm for nm in names if nm in known_F]
    u = ca.SX.sym("u", n * len(free))
    parts = []
    for nm in names:
        if nm in known_y:
            parts.append(ca.DM(np.asarray(space.moved(unloaded[nm], np.asarray(known_y[nm], float).reshape(n)), float)))
        else:
            j = free.index(nm)
            parts.append(u[n * j:n * j + n])
    Y = ca.vertcat(*parts)
    rest = ca.DM.zeros(n)
    Fe = model.elastic(Y, rest, rest)
    F = np.concatenate([np.asarray(known_F[nm], float).reshape(n) for nm in rows]) if rows else np.zeros(0)
    r = ca.vertcat(*[Fe[model.slice(nm)] for nm in rows]) - ca.DM(F)
    fn = ca.Function("newton_statics", [u], [r, ca.jacobian(r, u), Fe])
    x = np.concatenate([np.asarray(space.moved(unloaded[nm], start.node(nm)[0]), float).ravel() for nm in free]) \
        if free else np.zeros(0)
    x = _newton(fn, x, _TOL * max(1.0, float(np.abs(F).max()) if F.size else 1.0))
    Fe_sol = np.asarray(fn(x)[2], float).ravel()
    Ysol = np.asarray(ca.Function("Y", [u], [Y])(x), float).ravel()
    y = np.concatenate([np.asarray(space.increment(unloaded[nm], Ysol[model.slice(nm)]), float).ravel()
                        for nm in names])
    for nm in known_y:  # the given displacements exactly, as the linear statics returns them
        y[model.slice(nm)] = np.asarray(known_y[nm], float).reshape(n)
    for nm in rows:
        Fe_sol[model.slice(nm)] = np.asarray(known_F[nm], float).reshape(n)
    return Statics(y=y, Fe=Fe_sol, names=names, n=n)


def _newton(fn: ca.Function, x: np.ndarray, tol: float) -> np.ndarray:
    """Newton's method on ``fn(x) -> (r, J, ...)`` with a backtracking line search on ‖r‖."""
    r, J = (np.asarray(v, float) for v in fn(x)[:2])
    r = r.ravel()
    for _ in range(_MAX_ITER):
        norm = float(np.abs(r).max()) if r.size else 0.0
        if norm <= tol:
            return x
        try:
            step = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            raise ModelError("statics: the tangent stiffness is singular at a Newton iterate "
                             f"(residual {norm:.3g} N); the element cannot carry these forces") from None
        alpha = 1.0
        while True:
            xn = x + alpha * step
            rn, Jn = (np.asarray(v, float) for v in fn(xn)[:2])
            rn = rn.ravel()
            if np.all(np.isfinite(rn)) and float(np.abs(rn).max()) < norm or alpha < 1e-4:
                break
            alpha *= 0.5
        x, r, J = xn, rn, Jn
    norm = float(np.abs(r).max()) if r.size else 0.0
    if not norm <= tol:
        raise ModelError(f"statics: Newton on the nonlinear elastic equations ended with residual {norm:.3g} N "
                         f"after {_MAX_ITER} iterations (the forces may exceed what the element can carry)")
    return x
