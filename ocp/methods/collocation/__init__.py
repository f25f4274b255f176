"""Direct collocation of the nominal: the task laid out as an NLP, its modes and solvers.

Public API
----------
- :func:`solve_collocation` ``(task, options) -> Nominal``: method "collocation" on a
  :class:`~ocp.model.task.Task` of a :class:`~ocp.model.system.System`, sampled on the system's
  output grid; ``options`` the validated :class:`~ocp.spec.options.CollocationSpec` (scheme,
  degree, mesh, mesh_tol, mesh_max_iterations, mesh_max_intervals, intervals, mode, solver, tol,
  max_iter, objective, bounds, free_phases, joint_space, limits, verbose, solver_options) as the
  pipeline resolves them (:func:`ocp.spec.with_collocation` applies overrides; nothing here does).
  The mesh is adaptive unless ``intervals`` is given (:mod:`.mesh`); the output's rates come
  from the model's rows where they are its unknowns (:mod:`.rates`).  With ``joint_space=True`` the arms' joints are NLP unknowns
  (:mod:`.joints`) and the nominal's q/dq/ddq/tau columns come from the NLP solution.
- :func:`run`: the same, returning the :class:`~ocp.methods.collocation.method.CollocationRun` (transcription, raw
  solution, objective) before the status check, for benchmarks and extensions.
- :func:`ocp.methods.collocation.sensitivity.collocation_sensitivities` ``(task, options)``: the
  nominal and its columns' derivatives in the system's parameters (``task.system.theta``).
- Building blocks: :mod:`.coefficients`, :mod:`.blocks`, :mod:`.transcription` (model-free),
  :mod:`.layout` (where the task's unknowns sit in ``p``), :mod:`.problem` (the task's path
  rows), :mod:`.objectives` (the named objective terms), :mod:`.guess`, :mod:`.optimal` (the
  optimal mode's bounds, terminal rows and record), :mod:`.joints` (the arms in joint space),
  :mod:`.solvers`, :mod:`.result`, :mod:`.mesh`, :mod:`.rates`, :mod:`.method`.

The package imports its heavy parts lazily.
"""
from __future__ import annotations


def solve_collocation(task, options, guess=None):
    """See :func:`ocp.methods.collocation.method.solve_collocation`."""
    from ocp.methods.collocation.method import solve_collocation as _solve

    return _solve(task, options, guess)


def run(task, options, guess=None):
    """See :func:`ocp.methods.collocation.method.run`."""
    from ocp.methods.collocation.method import run as _run

    return _run(task, options, guess)


__all__ = ["solve_collocation", "run"]
