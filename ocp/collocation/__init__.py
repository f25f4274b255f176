"""Direct collocation of the nominal: transcription, modes, solvers.

Public API
----------
- :func:`solve` ``(spec, model=None, **overrides) -> Nominal``: method "collocation", sampled on
  the spec's output grid; ``overrides`` are fields of the spec's ``collocation:`` options
  (:class:`~ocp.collocation.options.CollocationSpec`: scheme, degree, intervals, mode, solver,
  tol, max_iter, objective, bounds, free_phases, joint_space, limits, verbose, solver_options).
  With ``joint_space=True`` the arms' joints are NLP unknowns (:mod:`.joints`) and the nominal's
  q/dq/ddq/tau columns come from the NLP solution.
- :func:`run`: the same, returning the :class:`~ocp.collocation.method.Run` (transcription, raw
  solution, objective) before the status check, for benchmarks and extensions.
- Building blocks: :mod:`.coefficients`, :mod:`.blocks`, :mod:`.transcription` (model-free),
  :mod:`.problem` (the spec's DAE), :mod:`.joints` (the arms in joint space), :mod:`.solvers`,
  :mod:`.result`, :mod:`.method`.

``ocp.spec`` imports :mod:`.options` from here, so this package imports its heavy parts lazily.
"""
from __future__ import annotations


def solve(spec, model=None, **overrides):
    """See :func:`ocp.collocation.method.solve`."""
    from .method import solve as _solve

    return _solve(spec, model, **overrides)


def run(spec, model=None, **overrides):
    """See :func:`ocp.collocation.method.run`."""
    from .method import run as _run

    return _run(spec, model, **overrides)


__all__ = ["solve", "run"]
