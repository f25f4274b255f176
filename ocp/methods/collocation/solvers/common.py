"""What the solver adapters share: the result, the status of CasADi's plugins, the thread limit,
the per-transcription cache of set-ups, and the registry of adapters.

An adapter (one module of this package per solver) is a :class:`SolverAdapter` registered with
:func:`register` under a name of :data:`ocp.spec.solvers.SOLVERS`, where the spec layer keeps
the names and the allow-lists of options.
"""
from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Optional

import casadi as ca
import numpy as np

from ocp.core import caches, progress
from ocp.errors import ModelError, SpecError
from ocp.results.nominal import Status
from ocp.spec.solvers import SOLVERS
from ocp.methods.collocation.derivatives import IntervalDerivatives
from ocp.methods.collocation.transcription import Transcription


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
    return caches.kept_on(tr, "solvers", key, make)


def _derivatives(tr: Transcription, rows: str = "all", hessian_rows: str | None = "all") -> IntervalDerivatives:
    return _cached(tr, ("interval", rows, hessian_rows),
                   lambda: IntervalDerivatives(tr, rows=rows, hessian_rows=hessian_rows))


def _settings(*values) -> tuple:
    """A hashable key of solver settings (``extra`` dicts as sorted JSON)."""
    return tuple(json.dumps(v, sort_keys=True, default=str) if isinstance(v, dict) else v for v in values)


#: The solver's function evaluations in CasADi's ``nlpsol`` stats (``t_wall_<name>``): the objective,
#: the constraints, the objective's gradient, the constraint Jacobian and the Lagrangian Hessian.
EVALUATIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def time_split(stats: dict, solve: float) -> dict:
    """The solve's wall time split (s) from the plugin's stats: ``solve_<evaluation>`` per function of
    :data:`EVALUATIONS` the solver called (``t_wall_<evaluation>``), ``solve_evaluations`` their
    sum and ``solve_solver`` the rest of the solve's wall time ``solve`` (the solver's own work:
    IPOPT's iterations and linear algebra, MUMPS); empty when the plugin times no evaluation."""
    if not any(f"t_wall_{k}" in stats for k in EVALUATIONS):
        return {}
    total = float(stats.get("t_wall_total", solve))
    parts = {f"solve_{k}": float(stats[f"t_wall_{k}"]) for k in EVALUATIONS if f"t_wall_{k}" in stats}
    evals = float(sum(parts.values()))
    return {**parts, "solve_evaluations": evals, "solve_solver": max(float(total) - evals, 0.0)}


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
    solve = time.perf_counter() - tic
    timings = {"setup": setup, "solve": solve, **time_split(st, solve)}
    res = _finish(r["x"], status_of(st), st.get("iter_count"), timings, describe(st))
    res.lam_g, res.lam_x = (np.asarray(r[k], float).ravel() for k in ("lam_g", "lam_x"))
    return res


@dataclass(frozen=True)
class SolveRequest:
    """The settings of one solve (the arguments of :func:`~ocp.methods.collocation.solvers.solve_nlp`)."""

    feasibility: bool
    tol: float
    max_iter: int
    verbose: bool = False
    extra: dict = field(default_factory=dict)
    optimality_tol: float = 1e-6
    derivatives: str = "interval"
    hessian: str = "exact"


class SolverAdapter:
    """One solver of the collocation NLP: ``name`` (a key of :data:`ocp.spec.solvers.SOLVERS`),
    ``available()`` (its CasADi plugin or library is installed) and ``solve(tr, request)``, which
    maps the solver's outcome onto :class:`~ocp.results.nominal.Status` and never raises on a solver failure."""

    name: str = ""

    def available(self) -> bool:
        return True

    def solve(self, tr: Transcription, request: SolveRequest) -> SolverResult:
        raise NotImplementedError


#: The registered adapters by name.
ADAPTERS: dict[str, SolverAdapter] = {}


def register(adapter: SolverAdapter) -> SolverAdapter:
    """Add ``adapter`` to :data:`ADAPTERS`; its name must be a solver of :data:`ocp.spec.solvers.SOLVERS`
    (where the spec's literal, the command line and the checks read the names)."""
    if adapter.name not in SOLVERS:
        raise ModelError(f"solver adapter {adapter.name!r}: not declared in ocp.spec.solvers.SOLVERS "
                         f"(declared: {', '.join(SOLVERS)})")
    ADAPTERS[adapter.name] = adapter
    return adapter


def adapter_for(solver: str) -> SolverAdapter:
    """The registered adapter of ``solver``; an unknown or uninstalled solver is a ModelError."""
    if solver not in ADAPTERS:
        raise ModelError(f"unknown collocation solver {solver!r}; expected one of {', '.join(ADAPTERS)}")
    adapter = ADAPTERS[solver]
    if not adapter.available():
        raise ModelError(f"solver {solver}: its CasADi plugin is not installed; expected one of the installed "
                         f"solvers {', '.join(n for n, a in ADAPTERS.items() if a.available())}")
    return adapter
