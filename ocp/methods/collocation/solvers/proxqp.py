"""The ``proxqp`` adapter: ``casadi.conic('proxqp')`` on the exact QP data.

Refused unless the problem is linear-quadratic (checked numerically: Jacobian and Hessian
constant between two points).  Fast on the undamped book problem but slow to converge on the
damped one (benchmarks/RESULTS.md, "Solvers: ipopt, fatrop, proxqp" and "Measurements behind the
code's choices").  Its QP data are numbers of the current parameters: it is set up at every call.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ocp.errors import ModelError
from ocp.methods.collocation.solvers.common import (
    SolveRequest,
    SolverAdapter,
    SolverResult,
    _cached,
    _finish,
    register,
    unified_status,
)


class Proxqp(SolverAdapter):
    """proxqp through CasADi's conic interface (linear-quadratic problems only)."""

    name = "proxqp"

    def available(self) -> bool:
        return bool(ca.has_conic("proxqp"))

    def solve(self, tr, request: SolveRequest) -> SolverResult:
        r = request
        return _proxqp(tr, r.tol, r.max_iter, r.verbose, dict(r.extra))


def _qp_data(tr):
    w = tr.w
    # the expressions once per transcription: Transcription.fn then makes each Function once per parameters
    J, grad, H = _cached(tr, ("qp_expressions",),
                         lambda: (ca.jacobian(tr.g, w), ca.gradient(tr.f, w), ca.hessian(tr.f, w)[0]))
    return tr.fn("g", tr.g, J), tr.fn("f", tr.f, grad, H)


def _proxqp(tr, tol, max_iter, verbose, extra):
    tic = time.perf_counter()
    g_f, f_f = _qp_data(tr)
    x0 = tr.variables.init
    x1 = x0 + 0.1 * (1.0 + np.abs(x0)) * np.cos(np.arange(x0.size))  # a second, unrelated point
    (g0, A0), (g1, A1) = g_f(x0), g_f(x1)
    (_, c0, H0), (_, c1, H1) = f_f(x0), f_f(x1)
    if abs(ca.norm_inf(A0 - A1)) > 1e-9 * max(1.0, float(ca.norm_inf(A0))) or \
            abs(ca.norm_inf(H0 - H1)) > 1e-9 * max(1.0, float(ca.norm_inf(H0))):
        raise ModelError("solver proxqp: the collocation problem is not linear-quadratic (its Jacobian or Hessian "
                         "changes with the unknowns); use ipopt, fatrop or newton")
    A, H = ca.sparsify(A0), ca.sparsify(H0)
    b = np.asarray(g0).ravel() - np.asarray(A @ ca.DM(x0)).ravel()  # g(x) = A x + b
    c = np.asarray(c0).ravel() - np.asarray(H @ ca.DM(x0)).ravel()
    opts = {"proxqp": {"eps_abs": tol, "max_iter": max_iter, "verbose": bool(verbose)}, "error_on_fail": False}
    opts.update(extra)
    S = ca.conic("collocation", "proxqp", {"h": H.sparsity(), "a": A.sparsity()}, opts)
    setup = time.perf_counter() - tic
    tic = time.perf_counter()
    r = S(h=H, g=c, a=A, lba=tr.constraints.lb - b, uba=tr.constraints.ub - b, lbx=tr.variables.lb, ubx=tr.variables.ub,
          x0=x0)
    st = S.stats()
    return _finish(r["x"], unified_status(st), st.get("iter_count"), {"setup": setup, "solve": time.perf_counter() - tic},
                   f"proxqp: {st.get('return_status', '')}")


register(Proxqp())
