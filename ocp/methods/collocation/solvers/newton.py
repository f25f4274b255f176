"""The ``newton`` adapter (``auto`` in mode feasibility): Newton's method on the equality rows.

The rows are square in mode feasibility; one sparse LU per step (scipy's SuperLU) on their
Jacobian; bounds and joint limits are then checked on the solution and each violated row named
(status infeasible).  It takes the interval derivatives of :mod:`..derivatives` unless
``derivatives='casadi'``.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ocp.core import progress
from ocp.errors import ModelError
from ocp.results.nominal import Status
from ocp.methods.collocation.solvers.common import (
    SolveRequest,
    SolverAdapter,
    SolverResult,
    _cached,
    _derivatives,
    _finish,
    register,
)


class Newton(SolverAdapter):
    """Newton's method with SuperLU (scipy), for the square systems of mode feasibility."""

    name = "newton"

    def available(self) -> bool:
        try:
            import scipy.sparse.linalg  # noqa: F401
        except ImportError:
            return False
        return True

    def solve(self, tr, request: SolveRequest) -> SolverResult:
        return _newton(tr, request.tol, request.max_iter, request.verbose, request.derivatives)


class _Evaluation:
    """``(x, p) -> (g, J)`` of a Function ``F(x, p) -> (g, J)`` through one CasADi buffer, made once.

    The arguments and results are numpy arrays CasADi reads and writes in place: no conversion to
    and from DM per call, which on a long mesh costs many times the evaluation itself
    (benchmarks/RESULTS.md, "Measurements behind the code's choices").  ``J`` comes back as a scipy
    CSC matrix on F's sparsity.  One buffer: not for concurrent calls on one transcription.
    """

    def __init__(self, F: ca.Function):
        sg, sp = F.sparsity_out(0), F.sparsity_out(1)
        self.g_rows, self.size = np.asarray(sg.row(), dtype=np.int64), sg.numel()
        self.shape, self.row, self.colind = sp.shape, np.asarray(sp.row()), np.asarray(sp.colind())
        self.args = [np.zeros(F.nnz_in(k)) for k in range(F.n_in())]
        self.res = [np.zeros(F.nnz_out(0)), np.zeros(sp.nnz())]
        self.buffer, self.trigger = F.buffer()
        for k, a in enumerate(self.args):
            self.buffer.set_arg(k, memoryview(a))
        for k, a in enumerate(self.res):
            self.buffer.set_res(k, memoryview(a))

    def __call__(self, *args):
        from scipy.sparse import csc_matrix

        for buf, a in zip(self.args, args):
            buf[:] = a
        self.trigger()
        g = np.zeros(self.size)
        g[self.g_rows] = self.res[0]
        return g, csc_matrix((self.res[1].copy(), self.row, self.colind), shape=self.shape)


def _newton(tr, tol, max_iter, verbose, derivatives="interval"):
    """Newton on the equality rows (square in mode feasibility); bounds and limits checked on the solution."""
    from scipy.sparse.linalg import splu

    C = tr.constraints
    lb, ub = C.lb, C.ub
    eq = np.flatnonzero(lb == ub)
    if eq.size != tr.variables.size:
        raise ModelError(f"solver newton: needs as many equations as unknowns, got {eq.size} equations for "
                         f"{tr.variables.size} unknowns (mode: feasibility); use ipopt")
    tic = time.perf_counter()
    progress.note("set-up")
    if derivatives == "interval":
        F = _cached(tr, ("newton", derivatives),
                    lambda: _Evaluation(_derivatives(tr, rows="equality", hessian_rows=None).jac_g))
    else:  # the parameters an input, like the interval derivatives': the Function outlives their values
        F = _cached(tr, ("newton", derivatives), lambda: _Evaluation(ca.Function(
            "newton", [tr.w, tr.par], [tr.g, ca.jacobian(tr.g[eq.tolist()], tr.w)])))
    par = tr.parameter_values()
    setup = time.perf_counter() - tic

    def evaluate(x):
        g, J = F(x, par)
        return g, J[eq] if J.shape[0] != eq.size else J

    tic = time.perf_counter()
    x = tr.variables.init.copy()
    status, it, msg = Status.ITERATION_LIMIT, 0, "newton: iteration limit"
    g = np.full(C.size, np.nan)
    for it in range(max_iter + 1):
        g, Jm = evaluate(x)
        r = g[eq] - lb[eq]
        err = float(np.max(np.abs(r))) if r.size else 0.0
        progress.note(f"step {it}, max|g| = {err:.1e}")
        if verbose:
            print(f"newton {it:3d}  max|g| = {err:.3e}")  # noqa: T201 (opt-in progress)
        if not np.isfinite(err):
            status, msg = Status.NAN, "newton: non-finite residual"
            break
        if err <= tol:
            status, msg = Status.SOLVED, f"newton: converged, max|g| = {err:.3g}"
            break
        if it == max_iter:
            break
        try:
            dx = splu(Jm.tocsc()).solve(-r)
        except RuntimeError as err_lu:
            status, msg = Status.FAILED, f"newton: singular Jacobian ({err_lu})"
            break
        x = x + dx
        if np.max(np.abs(dx)) <= 1e-15 * (1 + np.max(np.abs(x))):
            g = evaluate(x)[0]
            err = float(np.max(np.abs(g[eq] - lb[eq])))
            # a stalled step is only a success if the residual is small: never "acceptable" by itself
            status = Status.SOLVED if err <= tol else Status.ACCEPTABLE if err <= 1e3 * tol else Status.FAILED
            if not np.isfinite(err):
                status = Status.NAN
            msg = f"newton: step stalled at max|g| = {err:.3g}"
            break
    if status in (Status.SOLVED, Status.ACCEPTABLE) and eq.size < C.size:
        # the equations fix the solution: a bound or a joint limit can only be verified on it
        viol = np.where(np.isnan(g), np.inf, np.maximum(np.maximum(lb - g, g - ub), 0.0))
        bad = viol > tol
        if np.any(bad):
            worst = C.worst(np.where(bad, viol, 0.0), 3)
            status = Status.INFEASIBLE
            msg = (f"newton: the equations are solved (max|g| = {err:.3g}) but {int(bad.sum())} limit or bound rows "
                   "are violated: " + "; ".join(f"{n} by {v:.3g}" for n, v in worst if v > tol))
    return _finish(x, status, it, {"setup": setup, "solve": time.perf_counter() - tic}, msg)


register(Newton())
