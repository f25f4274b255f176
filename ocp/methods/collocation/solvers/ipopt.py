"""The ``ipopt`` adapter: CasADi's ``nlpsol('ipopt')`` with MUMPS.

For square feasibility systems MUMPS' permuting/scaling is switched off (with it, MUMPS fails
with INFO(1) = −9 from N ≈ 1000 on this KKT structure, docs/examples.md, 'Solver notes the
defaults rest on').  It takes the interval derivatives of :mod:`..derivatives` unless
``derivatives='casadi'``; its Hessian is exact, limited-memory, or that of the cost and the
equality rows only.
"""
from __future__ import annotations

import time

from ocp.results.nominal import Status
from ocp.methods.collocation.solvers.common import (
    SolveRequest,
    SolverAdapter,
    SolverResult,
    _derivatives,
    _nlpsol,
    _settings,
    register,
)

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


class Ipopt(SolverAdapter):
    """IPOPT through CasADi (the default of mode optimal)."""

    name = "ipopt"

    def available(self) -> bool:
        import casadi as ca

        return bool(ca.has_nlpsol("ipopt"))

    def solve(self, tr, request: SolveRequest) -> SolverResult:
        r = request
        return _ipopt(tr, r.feasibility, r.tol, r.max_iter, r.verbose, dict(r.extra), r.optimality_tol,
                      r.derivatives, r.hessian)


def _ipopt(tr, feasibility, tol, max_iter, verbose, extra, optimality_tol=1e-6, derivatives="interval",
           hessian="exact"):
    opts = {"ipopt.tol": tol if feasibility else optimality_tol, "ipopt.constr_viol_tol": tol, "ipopt.max_iter": max_iter, "ipopt.print_level": 5 if verbose else 0,
            "ipopt.sb": "yes", "print_time": bool(verbose), "calc_lam_p": False}
    if feasibility:
        # zero Hessian + square Jacobian: MUMPS' default permuting/scaling breaks down (docs/examples.md, 'Solver notes the defaults rest on')
        opts.update({"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0})
    else:
        # MUMPS' QAMD ordering in the optimal mode: IPOPT is faster than with MUMPS' own choice on the
        # joint-space arms, at the same optimum (benchmarks/RESULTS.md, "MUMPS ordering in the optimal mode")
        opts["ipopt.mumps_pivot_order"] = 6
    if tr.square:
        opts["ipopt.hessian_approximation"] = "exact"
    if hessian == "limited-memory":
        # MUMPS' AMD ordering: a shorter solve than its default with this Hessian (benchmarks/RESULTS.md,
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


register(Ipopt())
