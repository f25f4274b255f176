"""One built collocation problem re-solved at new parameter values: the variants of one structure.

A spec leaf that does not change the structure (a mass, a stiffness, a profile's amplitude:
:mod:`ocp.spec.parameters`) can be a parameter ``theta`` of the system and of the NLP instead of a
number (:func:`ocp.methods.collocation.method.run` on a system built with ``theta``).  A :class:`Built`
keeps such a run: its model, its transcription and the solver the transcription caches
(:mod:`.solvers`).  :meth:`Built.resolve` makes a variant's values the NLP's parameters
(:meth:`~.transcription.Transcription.set_parameters`, no new graph), starts from a given
solution (an earlier variant's) and solves again: no model build, no transcription, no solver
set-up.

What is checked afterwards is the variant's own: :meth:`Built.variant_run` pairs the solution
with the variant's *numeric* system (``ElasticDAE(Task(system_v), opts)``), so the output
sampling and the independent Newton's-law residuals (:func:`.method.nominal_of`) are computed
with the variant's numbers, not with the parametric graph that was solved.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.model.task import Task
from ocp.spec.options import CollocationSpec
from ocp.spec.parameters import Parameters
from ocp.methods.collocation.method import CollocationRun, run
from ocp.methods.collocation.problem import ElasticDAE
from ocp.methods.collocation.solvers import solve_nlp

__all__ = ["Built", "VariantRun", "build_run", "interned", "set_start"]


# Numeric model Functions by the digest of their serialization: the same instructions and
# constants (to the last bit), so the same numbers.  A variant's model is built anew from its
# numbers, but its kinematic Functions (twist, twist_dot, object_rotation, ...) do not depend on
# a mass or a stiffness: taking the one already seen keeps CasADi's maps of it (a map of N
# samples costs O(N) to make), which the output sampling of every variant needs again.
KEPT_FUNCTIONS = 64  # the most recently used (a mass-dependent Function is new in every variant)
_INTERNED = caches.cache("collocation.interned_functions", KEPT_FUNCTIONS)


def interned(model):
    """A copy of ``model`` whose numeric Functions are identical ones seen before, where there are."""
    return model.with_functions({name: _intern(fn) for name, fn in model.functions.items()})


def interned_task(task: Task) -> Task:
    """``task`` on a new system whose model's Functions are :func:`interned` (the same forces)."""
    return Task(replace(task.system, model=interned(task.model)), forces=task.schedule)


def _intern(fn: ca.Function) -> ca.Function:
    return _INTERNED.get_or_make(caches.function_digest(fn), lambda: fn)


def set_start(tr, w: np.ndarray) -> None:
    """Make ``w`` (a vector in the transcription's layout) the solvers' starting point ``tr.variables.init``."""
    for name, values in tr.variables.unpack(w).items():
        tr.variables.blocks[name].init = values


@dataclass
class VariantRun(CollocationRun):
    """A variant's :class:`~.method.CollocationRun` on a shared build.

    The same run, but its samples at a time grid are computed once: :func:`.method.nominal_of`
    samples the output grid twice (the residuals, then the columns), which on a re-solve costs
    more than the solve.  It shares the build's transcription, whose parameters are this
    variant's only until the build's next re-solve: take its nominal before that.
    """

    _samples: list = field(default_factory=list, repr=False)

    def trajectories(self, t):
        t = np.asarray(t, dtype=float)
        for grid, traj in self._samples:
            if grid.shape == t.shape and np.array_equal(grid, t):
                return traj
        traj = super().trajectories(t)
        self._samples.append((t.copy(), traj))
        return traj


@dataclass
class Built:
    """A collocation run whose NLP takes the leaves ``parameters`` as its ``theta``.

    Attributes
    ----------
    first : CollocationRun
        The run it was built (and first solved) with: its options, parametric model and
        transcription are what every re-solve uses.
    parameters : Parameters
        The leaves (paths, the first variant's values, units, kinds).
    guess : ndarray
        The transcription's own starting point (from the first variant's system), used when no
        earlier solution is given.
    """

    first: CollocationRun
    parameters: Parameters
    guess: np.ndarray
    _theta: np.ndarray = field(default=None, repr=False)

    @property
    def paths(self) -> tuple[str, ...]:
        return self.parameters.paths

    def set_values(self, theta) -> None:
        """Make ``theta`` (one value per path, SI) the NLP's parameters.

        The prescribed signals (the parameter vector's other rows) depend on the ``signal``
        leaves only (:mod:`ocp.spec.parameters`): when those are unchanged the signal rows are kept
        and only the ``theta`` rows change; otherwise the signals are evaluated anew.
        """
        tr = self.first.tr
        theta = np.asarray(theta, dtype=float).ravel()
        if theta.size != len(self.parameters):
            raise ValueError(f"parameters: expected {len(self.parameters)} values "
                             f"({', '.join(self.paths)}), got {theta.size}")
        signal = np.array([p.kind == "signal" for p in self.parameters.items], dtype=bool)
        if self._theta is not None and np.array_equal(theta[signal], self._theta[signal]):
            values = np.array(tr.parameter_values(), dtype=float)
            values[:theta.size] = theta
            tr.set_parameters(values=values)
        else:
            tr.set_parameters(theta=theta)
        self._theta = theta

    def resolve(self, task: Task, theta, start: np.ndarray | None = None) -> CollocationRun:
        """Solve the variant whose task is ``task`` (its swept leaves ``theta``) on this build.

        Parameters
        ----------
        task : Task
            The variant's task, of a system of numbers (:func:`ocp.pipeline.system_of` without
            ``theta``); the same structure as the first (only the leaves :attr:`paths` differ).
        theta : array_like
            Its values of :attr:`paths` (SI units).
        start : ndarray, optional
            The solvers' starting point (an earlier variant's solution); default :attr:`guess`.

        Returns
        -------
        CollocationRun
            The variant's run (:meth:`variant_run`); never raises on a solver failure.
            ``timings``: ``build`` 0, ``parameters`` (setting the values, s), ``solver_setup``
            and ``solve`` (s).
        """
        r = self.first
        tic = time.perf_counter()
        self.set_values(theta)
        set_start(r.tr, self.guess if start is None else start)
        t_par = time.perf_counter() - tic
        o = r.opts
        res = solve_nlp(r.tr, o.chosen_solver, o.mode == "feasibility", o.tol, o.max_iter, o.verbose,
                        o.solver_options, o.optimality_tol, o.derivatives, o.hessian)
        timings = {"build": 0.0, "parameters": t_par, "solver_setup": res.timings.get("setup", 0.0),
                   "solve": res.timings.get("solve", 0.0)}
        return self.variant_run(task, res, timings)

    def variant_run(self, task: Task, result, timings: dict) -> CollocationRun:
        """The solution ``result`` of this build's NLP paired with the variant's numeric ``task``.

        The transcription (its mesh, its layout, its parameters: the variant's, just set) is
        shared; the model, the task and the layout the nominal is sampled and checked with are
        the variant's own numbers.
        """
        tic = time.perf_counter()
        dae = ElasticDAE(interned_task(task), self.first.opts)
        timings = {**timings, "variant_model": time.perf_counter() - tic}
        # whatever else the first run records about its transcription (its options, its mesh) holds here too
        shared = {f.name: getattr(self.first, f.name) for f in fields(CollocationRun)}
        return VariantRun(**{**shared, "dae": dae, "result": result, "timings": timings})


def build_run(task: Task, options: CollocationSpec, variant: Task) -> tuple[Built, CollocationRun]:
    """Build the collocation problem of ``task``, whose system was built with the swept leaves as
    parameters (``task.system.theta``), and solve it.

    Parameters
    ----------
    task : Task
        The first variant's task on a parametric system (:func:`ocp.pipeline.system_of` with
        ``theta``: :func:`ocp.spec.parameters.parameters_of` refuses a leaf that changes the
        structure).
    options : CollocationSpec
        The validated options.
    variant : Task
        The same variant's task on a system of numbers, its nominal checked with.

    Returns
    -------
    (Built, CollocationRun)
        The build, and the first variant's run (:meth:`Built.variant_run`: checked with the
        numeric ``variant``, like every later variant).
    """
    parameters = task.system.theta
    if parameters is None:
        raise ValueError("expected the task of a system built with parameters (ocp.pipeline.system_of(spec, theta))")
    first = run(task, options)
    # the start the first solve used (the solvers start from tr.variables.init)
    built = Built(first, parameters, first.tr.variables.init.copy(), parameters.values)
    return built, built.variant_run(variant, first.result, first.timings)
