"""The solvers of a :class:`~ocp.methods.collocation.transcription.Transcription`: one adapter module each.

:mod:`.ipopt` (MUMPS), :mod:`.fatrop` (the stage-wise structure), :mod:`.proxqp` (linear-quadratic
problems only) and :mod:`.newton` (``auto`` in mode feasibility: the square system, one sparse LU
per step) each define a :class:`~.common.SolverAdapter` (its ``available()``, its status mapping
onto :class:`ocp.results.nominal.Status`) and register it under its name of
:data:`ocp.spec.solvers.SOLVERS`, which keeps the names and the allow-lists of options for the
spec layer.  :func:`solve_nlp` dispatches through the registry; a new solver is a
:class:`~ocp.spec.solvers.SolverInfo` there and one module here, imported below.  Every solve
runs with at most ``OCP_SOLVER_THREADS`` (default 1) BLAS/OpenMP threads.

What a solver builds from the transcription alone (the interval derivatives, Newton's Jacobian
Function, the ``nlpsol`` of ipopt or fatrop) is kept on the transcription, keyed by the settings
it depends on: the NLP's parameters are an input of each, so a re-solve with new parameter values
(:meth:`Transcription.set_parameters`) or a new start (``tr.variables.init``) pays no set-up.
proxqp's QP data are numbers of the current parameters: it is set up at every call.
"""
from __future__ import annotations

from ocp.core import progress
from ocp.methods.collocation.solvers import fatrop, ipopt, newton, proxqp  # noqa: F401  (each registers its adapter)
from ocp.methods.collocation.solvers.common import (
    ADAPTERS,
    THREADS_ENV,
    SolveRequest,
    SolverAdapter,
    SolverResult,
    _thread_limit,
    adapter_for,
    register,
    solver_threads,
    unified_status,
)
from ocp.methods.collocation.solvers.fatrop import FatropSetupWarning, fatrop_setup_estimate
from ocp.methods.collocation.solvers.ipopt import IPOPT_STATUS, ipopt_status
from ocp.methods.collocation.transcription import Transcription

__all__ = ["ADAPTERS", "IPOPT_STATUS", "THREADS_ENV", "FatropSetupWarning", "SolveRequest", "SolverAdapter",
           "SolverResult", "adapter_for", "fatrop_setup_estimate", "ipopt_status", "register", "solve_nlp",
           "solver_threads", "unified_status"]


def solve_nlp(tr: Transcription, solver: str, feasibility: bool, tol: float, max_iter: int, verbose: bool = False,
          extra: dict | None = None, optimality_tol: float = 1e-6, derivatives: str = "interval",
          hessian: str = "exact") -> SolverResult:
    """Solve the transcription's NLP with ``solver``; never raises on a solver failure.

    ``derivatives``: 'interval' (:mod:`.derivatives`) or 'casadi' (CasADi's AD of the whole NLP);
    ``hessian`` (ipopt): 'exact', 'limited-memory' or 'equality' (cost and equality rows only).
    """
    adapter = adapter_for(solver)
    request = SolveRequest(feasibility, tol, max_iter, verbose, dict(extra or {}), optimality_tol, derivatives, hessian)
    with _thread_limit(), progress.stage(solver):
        return adapter.solve(tr, request)
