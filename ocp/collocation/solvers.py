"""Solver adapters for a :class:`~ocp.collocation.transcription.Transcription`, and their status.

- ``ipopt``: MUMPS; for square feasibility systems MUMPS' permuting/scaling is switched off
  (with it, MUMPS fails with INFO(1) = −9 from N ≈ 1000 on this KKT structure, docs/examples.md, 'Solver notes the defaults rest on').
- ``fatrop``: the transcription's stage-wise layout is passed as the explicit structure
  (``structure_detection='manual'``).  Its set-up grows as N² (CasADi 3.8.2's
  ``FatropInterface::blocksparsity``): a :class:`FatropSetupWarning` and a note in the result's
  message when the estimate exceeds 5 s; it takes CasADi's derivatives only.  Use it for N up to ~2000.
- ``proxqp``: ``casadi.conic`` on the exact QP data; refused unless the problem is
  linear-quadratic (checked numerically: Jacobian and Hessian constant between two points).
  Fast on the undamped book problem (0.6 s at N = 8000) but slow to converge on the damped one
  (45 s at N = 1000).
- ``newton`` (``auto`` in mode feasibility): Newton's method on the equality rows (square in mode
  feasibility) with one sparse LU per step (scipy's SuperLU) on their Jacobian; bounds and joint
  limits are then checked on the solution and each violated row named (status infeasible).
- ``ipopt`` and ``newton`` take the interval derivatives of :mod:`.derivatives` unless
  ``derivatives='casadi'``; ipopt's Hessian is exact, limited-memory, or that of the cost and the
  equality rows only.  Every solve runs with at most ``OCP_SOLVER_THREADS`` (default 1) BLAS/OpenMP
  threads.
Every outcome maps onto :class:`ocp.nominal.Status`.

What a solver builds from the transcription alone (the interval derivatives, Newton's Jacobian
Function, the ``nlpsol`` of ipopt or fatrop) is kept on the transcription, keyed by the settings
it depends on: the NLP's parameters are an input of each, so a re-solve with new parameter values
(:meth:`Transcription.set_parameters`) or a new start (``tr.variables.init``) pays no set-up.
proxqp's QP data are numbers of the current parameters: it is set up at every call.
"""
from __future__ import annotations

import json
import os
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Optional

import casadi as ca
import numpy as np

from .. import progress
from ..errors import ModelError, SpecError
from ..nominal import Status
from .derivatives import IntervalDerivatives
from .transcription import Transcription

IPOPT_STATUS = {
    "Solve_Succeeded": Status.SOLVED,
    "Solved_To_Acceptable_Level": Status.ACCEPTABLE,
    "Feasible_Point_Found": Status.ACCEPTABLE,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_WallTime_Exceeded": Status.ITERATION_LIMIT,
    "Invalid_Number_Detected": Status.NAN,
}


def ipopt_status(return_status: str) -> Status:
    """IPOPT's return status → Status (anything unknown is FAILED)."""
    return IPOPT_STATUS.get(str(return_status), Status.FAILED)


def unified_status(stats: dict) -> Status:
    """CasADi's unified return status (fatrop, conic solvers) → Status."""
    if stats.get("success"):
        return Status.SOLVED
    uni = str(stats.get("unified_return_status", ""))
    if "LIMITED" in uni or "MAX_ITER" in uni:
        return Status.ITERATION_LIMIT
    if "NAN" in uni.upper() or "INVALID" in uni.upper():
        return Status.NAN
    if "INFEASIBLE" in uni.upper():
        return Status.INFEASIBLE
    return Status.FAILED


@dataclass
class SolverResult:
    x: np.ndarray
    status: Status
    iterations: int | None
    timings: dict = field(default_factory=dict)
    message: str = ""
    lam_g: Optional[np.ndarray] = None  # constraint multipliers, where the solver reports them
    lam_x: Optional[np.ndarray] = None


def _finite(x) -> bool:
    return bool(np.all(np.isfinite(x)))


def _finish(x, status, iterations, timings, message) -> SolverResult:
    x = np.asarray(x, dtype=float).ravel()
    if iterations is not None and (not isinstance(iterations, (int, np.integer)) or iterations < 0):
        iterations = None  # some plugins report -1 for "not counted"
    if not _finite(x):
        status, message = Status.NAN, f"{message}; the solution has non-finite entries"
    return SolverResult(x, status, iterations, timings, message)


THREADS_ENV = "OCP_SOLVER_THREADS"


def solver_threads() -> int:
    """BLAS/OpenMP threads inside a solve: ``OCP_SOLVER_THREADS`` (default 1; on 2–4 cores the extra
    threads busy-spin during function evaluation for no gain)."""
    raw = os.environ.get(THREADS_ENV, "1")
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise SpecError(THREADS_ENV, f"expected a positive whole number of threads in the environment variable "
                                     f"{THREADS_ENV}, got {raw!r}")
    return n


@contextmanager
def _thread_limit():
    """At most :func:`solver_threads` BLAS/OpenMP threads while solving (threadpoolctl, when installed;
    without it the command line sets OMP_NUM_THREADS/OPENBLAS_NUM_THREADS before numpy loads)."""
    n = solver_threads()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(limits=n):
        yield


def _cached(tr: Transcription, key: tuple, make):
    """``make()`` once per transcription and ``key`` (what it depends on besides the transcription)."""
    cache = tr.__dict__.setdefault("_solver_cache", {})
    if key not in cache:
        cache[key] = make()
    return cache[key]


def _derivatives(tr: Transcription, rows: str = "all", hessian_rows: str | None = "all") -> IntervalDerivatives:
    return _cached(tr, ("interval", rows, hessian_rows),
                   lambda: IntervalDerivatives(tr, rows=rows, hessian_rows=hessian_rows))


def _settings(*values) -> tuple:
    """A hashable key of solver settings (``extra`` dicts as sorted JSON)."""
    return tuple(json.dumps(v, sort_keys=True, default=str) if isinstance(v, dict) else v for v in values)


def solve_nlp(tr: Transcription, solver: str, feasibility: bool, tol: float, max_iter: int, verbose: bool = False,
          extra: dict | None = None, optimality_tol: float = 1e-6, derivatives: str = "interval",
          hessian: str = "exact") -> SolverResult:
    """Solve the transcription's NLP with ``solver``; never raises on a solver failure.

    ``derivatives``: 'interval' (:mod:`.derivatives`) or 'casadi' (CasADi's AD of the whole NLP);
    ``hessian`` (ipopt): 'exact', 'limited-memory' or 'equality' (cost and equality rows only).
    """
    with _thread_limit(), progress.stage(solver):
        return _solve(tr, solver, feasibility, tol, max_iter, verbose, dict(extra or {}), optimality_tol, derivatives,
                      hessian)


def _solve(tr, solver, feasibility, tol, max_iter, verbose, extra, optimality_tol, derivatives, hessian):
    if solver == "ipopt":
        return _ipopt(tr, feasibility, tol, max_iter, verbose, extra, optimality_tol, derivatives, hessian)
    if solver == "fatrop":
        return _fatrop(tr, tol if feasibility else optimality_tol, max_iter, verbose, extra)
    if solver == "proxqp":
        return _proxqp(tr, tol, max_iter, verbose, extra)
    if solver == "newton":
        return _newton(tr, tol, max_iter, verbose, derivatives)
    raise ValueError(f"unknown solver {solver!r}")


def _ipopt(tr, feasibility, tol, max_iter, verbose, extra, optimality_tol=1e-6, derivatives="interval",
           hessian="exact"):
    opts = {"ipopt.tol": tol if feasibility else optimality_tol, "ipopt.constr_viol_tol": tol, "ipopt.max_iter": max_iter, "ipopt.print_level": 5 if verbose else 0,
            "ipopt.sb": "yes", "print_time": bool(verbose), "calc_lam_p": False}
    if feasibility:
        # zero Hessian + square Jacobian: MUMPS' default permuting/scaling breaks down (docs/examples.md, 'Solver notes the defaults rest on')
        opts.update({"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0})
    else:
        # MUMPS' QAMD ordering in the optimal mode: IPOPT 1.2-3.4x faster than with MUMPS' own choice on
        # the joint-space arms, the same optimum (benchmarks/RESULTS.md, "MUMPS ordering in the optimal mode")
        opts["ipopt.mumps_pivot_order"] = 6
    if tr.square:
        opts["ipopt.hessian_approximation"] = "exact"
    if hessian == "limited-memory":
        # MUMPS' AMD ordering: 0.86x the solve time of its default with this Hessian (benchmarks/RESULTS.md,
        # "MUMPS ordering"; no gain with the exact one, which keeps the default); a solver option overrides it
        opts.update({"ipopt.hessian_approximation": "limited-memory", "ipopt.mumps_pivot_order": 0})
    derivs_setup = 0.0
    if derivatives == "interval":
        tic = time.perf_counter()
        D = _derivatives(tr, hessian_rows={"equality": "equality", "limited-memory": None}.get(hessian, "all"))
        opts.update(D.options(hessian=hessian != "limited-memory"))
        derivs_setup = time.perf_counter() - tic
    elif hessian == "equality":
        raise ValueError("hessian 'equality' needs derivatives 'interval'")
    opts.update(extra)
    # an exception inside IPOPT (e.g. a NaN in a callback) is NAN when it says so
    key = _settings(feasibility, tol, max_iter, verbose, extra, optimality_tol, derivatives, hessian)
    return _nlpsol(tr, "ipopt", opts, lambda st: ipopt_status(st["return_status"]),
                   lambda st: f"ipopt: {st['return_status']}",
                   lambda text: Status.NAN if "nan" in text.lower() else Status.FAILED, "", derivs_setup, key)


def _nlpsol(tr, plugin, opts, status_of, describe, error_status, error_prefix, setup: float = 0.0,
            key: tuple = ()) -> SolverResult:
    """Set up (once per ``key``: the settings ``opts`` came from) and call ``nlpsol(plugin)``, timing
    set-up (plus ``setup`` s spent before) and solve apart; an exception becomes a result."""
    tic = time.perf_counter()
    progress.note("set-up")
    S = _cached(tr, ("nlpsol", plugin, *key), lambda: ca.nlpsol("collocation", plugin, tr.nlp, opts))
    setup += time.perf_counter() - tic
    progress.note("solving")
    tic = time.perf_counter()
    try:
        r = S(**tr.bounds)
    except RuntimeError as err:
        return SolverResult(np.full(tr.variables.size, np.nan), error_status(str(err)), None,
                            {"setup": setup, "solve": time.perf_counter() - tic}, error_prefix + str(err).splitlines()[-1])
    st = S.stats()
    res = _finish(r["x"], status_of(st), st.get("iter_count"), {"setup": setup, "solve": time.perf_counter() - tic},
                  describe(st))
    res.lam_g, res.lam_x = (np.asarray(r[k], float).ravel() for k in ("lam_g", "lam_x"))
    return res


# CasADi 3.8.2's fatrop interface builds its stage block sparsities by repeated assignment into a
# growing sparse matrix (FatropInterface::blocksparsity): set-up grows as N².  Measured on the book
# example, whatever the structure option: 0.25 / 0.93 / 3.98 / 19.8 s at N = 500 / 1000 / 2000 / 4000.
FATROP_SETUP_S_PER_N2 = 1.24e-6
FATROP_WARN_S = 5.0


class FatropSetupWarning(UserWarning):
    """fatrop's set-up will take long (it grows as the square of the mesh intervals)."""


def fatrop_setup_estimate(intervals: int) -> float:
    """Estimated fatrop set-up time (s) at ``intervals`` mesh intervals (the measured N² law)."""
    return FATROP_SETUP_S_PER_N2 * float(intervals) ** 2


def _fatrop(tr, tol, max_iter, verbose, extra):
    est = fatrop_setup_estimate(tr.N)
    note = ""
    if est > FATROP_WARN_S:
        note = (f"fatrop: set-up estimated at ~{est:.0f} s for N = {tr.N} intervals (CasADi's fatrop interface "
                f"builds its block sparsities in O(N²)); ipopt sets up in linear time")
        warnings.warn(note, FatropSetupWarning, stacklevel=3)
    fopts = {"tol": tol, "max_iter": max_iter, "print_level": 5 if verbose else 0}
    fopts.update({k.removeprefix("fatrop."): v for k, v in extra.items()})
    opts = {"structure_detection": "manual", **tr.structure, "fatrop": fopts, "print_time": bool(verbose)}
    res = _nlpsol(tr, "fatrop", opts, unified_status, lambda st: f"fatrop: return status {st.get('return_status')}",
                  lambda text: Status.FAILED, "fatrop: ", key=_settings(tol, max_iter, verbose, extra))
    if note:
        res.message = f"{res.message}; {note}"
    return res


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


class _Evaluation:
    """``(x, p) -> (g, J)`` of a Function ``F(x, p) -> (g, J)`` through one CasADi buffer, made once.

    The arguments and results are numpy arrays CasADi reads and writes in place: no conversion
    to and from DM per call, which on the book example at N = 8000 costs ten times the
    evaluation itself.  ``J`` comes back as a scipy CSC matrix on F's sparsity.  One buffer:
    not for concurrent calls on one transcription.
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
