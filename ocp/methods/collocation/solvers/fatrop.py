"""The ``fatrop`` adapter: CasADi's ``nlpsol('fatrop')`` on the transcription's stage-wise layout.

The layout is passed as the explicit structure (``structure_detection='manual'``).  Its set-up
grows as N² (CasADi 3.8.2's ``FatropInterface::blocksparsity``): a :class:`FatropSetupWarning`
and a note in the result's message when the estimate exceeds :data:`FATROP_WARN_S`; it takes
CasADi's derivatives only.  Use it on meshes small enough to stay below that: ipopt sets up in
linear time.
"""
from __future__ import annotations

import warnings

from ocp.results.nominal import Status
from ocp.methods.collocation.solvers.common import (
    SolveRequest,
    SolverAdapter,
    SolverResult,
    _nlpsol,
    _settings,
    register,
    unified_status,
)

# CasADi 3.8.2's fatrop interface builds its stage block sparsities by repeated assignment into a
# growing sparse matrix (FatropInterface::blocksparsity): set-up grows as N².  The coefficient is
# fitted to set-up times on the book example, whatever the structure option (the times:
# benchmarks/RESULTS.md, "Measurements behind the code's choices"); it only decides the warning.
FATROP_SETUP_S_PER_N2 = 1.24e-6
FATROP_WARN_S = 5.0  # s of estimated set-up above which the run is warned


class FatropSetupWarning(UserWarning):
    """fatrop's set-up will take long (it grows as the square of the mesh intervals)."""


def fatrop_setup_estimate(intervals: int) -> float:
    """Estimated fatrop set-up time (s) at ``intervals`` mesh intervals (the fitted N² law)."""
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


class Fatrop(SolverAdapter):
    """fatrop through CasADi, with the transcription's stage structure."""

    name = "fatrop"

    def available(self) -> bool:
        import casadi as ca

        return bool(ca.has_nlpsol("fatrop"))

    def solve(self, tr, request: SolveRequest) -> SolverResult:
        r = request
        return _fatrop(tr, r.tol if r.feasibility else r.optimality_tol, r.max_iter, r.verbose, dict(r.extra))


register(Fatrop())
