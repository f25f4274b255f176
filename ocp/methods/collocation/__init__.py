"""Direct collocation of the nominal: the task laid out as an NLP, its modes and solvers.

Public API
----------
- :func:`solve_collocation` ``(spec, model=None, **overrides) -> Nominal``: method
  "collocation", sampled on the spec's output grid; ``overrides`` are fields of the spec's
  ``collocation:`` options (:class:`~ocp.spec.options.CollocationSpec`: scheme, degree,
  mesh, mesh_tol, mesh_max_iterations, mesh_max_intervals, intervals, mode, solver, tol,
  max_iter, objective, bounds, free_phases, joint_space, limits, verbose, solver_options).
  The mesh is adaptive unless ``intervals`` is given (:mod:`.mesh`); the output's rates come
  from the model's rows where they are its unknowns (:mod:`.rates`).  With ``joint_space=True`` the arms' joints are NLP unknowns
  (:mod:`.joints`) and the nominal's q/dq/ddq/tau columns come from the NLP solution.
- :func:`run`: the same, returning the :class:`~ocp.methods.collocation.method.Run` (transcription, raw
  solution, objective) before the status check, for benchmarks and extensions.
- Building blocks: :mod:`.coefficients`, :mod:`.blocks`, :mod:`.transcription` (model-free),
  :mod:`.layout` (where the task's unknowns sit in ``p``), :mod:`.problem` (the task's path
  rows), :mod:`.objectives` (the named objective terms), :mod:`.guess`, :mod:`.joints` (the arms
  in joint space), :mod:`.solvers`, :mod:`.result`, :mod:`.mesh`, :mod:`.rates`, :mod:`.method`.

The package imports its heavy parts lazily.
"""
from __future__ import annotations


def solve_collocation(spec, model=None, **overrides):
    """See :func:`ocp.methods.collocation.method.solve_collocation`."""
    from ocp.methods.collocation.method import solve_collocation as _solve

    return _solve(spec, model, **overrides)


def run(spec, model=None, **overrides):
    """See :func:`ocp.methods.collocation.method.run`."""
    from ocp.methods.collocation.method import run as _run

    return _run(spec, model, **overrides)


__all__ = ["solve_collocation", "run"]
