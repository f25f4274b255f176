"""The collocation mesh: the phases' starting edges, the error of each interval, h-refinement.

An adaptive run starts from a coarse mesh derived from the task's phases (:func:`initial_intervals`:
the book's Step 3 rule, which :mod:`ocp.spec.checks_collocation` applies to a spec at load), solves, and measures
each interval by Newton's law between its collocation points: the task's residual (the one
:class:`~ocp.methods.collocation.result.Trajectories` computes for the output) at the midpoints between
consecutive collocation points (and the interval start) and at the output samples inside the
interval.  At the collocation points the residual is zero to the solver's tolerance; between
them it is the polynomials' interpolation error seen through the model, in N (N·m), the same
quantity the nominal's output-grid check measures.  Intervals above the tolerance are split
(h-refinement) into as many equal parts as the residual's order of convergence asks for, and
the next solve starts from the previous solution sampled on the new mesh.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ocp.spec.checks_collocation import mesh_budget, phase_intervals
from ocp.methods.collocation.result import Trajectories

__all__ = ["initial_edges", "initial_intervals", "max_mesh_intervals", "uniform_edges", "IntervalErrors",
           "interval_errors", "refine", "residual_order", "total_intervals"]

# The order in h of the output-grid residual on Radau IIA, d = 3, between collocation points:
# d + 1 for positions, d for rates; 3 keeps the split on the safe side for lower degrees too.
# Which one the residual shows is the model's: where an unknown node's rate enters Newton's law
# (a damped connection, a mass) the residual holds a derivative of the polynomials, whose error
# between collocation points is O(h^d); with the unknown nodes all massless and undamped (order
# 0) it holds their positions only, O(h^(d+1)), and the split assumes POSITION_ORDER_GAIN more
# (fewer intervals for the same number of solves).  The orders measured from the first mesh to the
# second and the meshes both exponents give: benchmarks/RESULTS.md, "Measurements behind the
# code's choices".
RESIDUAL_ORDER = 3.0
POSITION_ORDER_GAIN = 1.0
# The horizon's first interval: its output sample at the start is an interval start, not a
# collocation point, where the rates converge an order slower (measured on the damped book
# example's gripping start, the same section)
START_ORDER = 2.0
SAFETY = 1.2        # split a little finer than the order predicts: one more solve costs more
MAX_SPLIT = 64      # parts of one interval per refinement (a solve costs more than intervals do)
TARGET = 0.5        # refine towards half the tolerance: the few intervals left just above it cost a whole solve


def uniform_edges(system, counts: list[int]) -> list[np.ndarray]:
    """Per phase of the system, ``counts[i] + 1`` equally spaced mesh points (s)."""
    return [np.linspace(t0, t1, n + 1) for (t0, t1), n in zip(system.phase_times(), counts)]


def _profiles(phase) -> list:
    """The profiles of a task phase's prescribed pose and of its follower forces' signals."""
    out = list(phase.pose.profiles)
    for f in (phase.forces or {}).values():
        out += list(f.signal.profiles)
    return out


def initial_intervals(task) -> list[int]:
    """Intervals per phase of the adaptive mesh's start: the spec checks' rule
    (:func:`ocp.spec.checks_collocation.phase_intervals`) on the task's phases, which also sees a
    load-distribution schedule."""
    return [phase_intervals(ph.t0, ph.t1, task.system.dt, _profiles(ph)) for ph in task.phases]


def initial_edges(task) -> list[np.ndarray]:
    """The adaptive mesh's start: the phases' Step 3 counts, uniform in each phase."""
    return uniform_edges(task.system, initial_intervals(task))


def max_mesh_intervals(task, opts) -> int:
    """The adaptive mesh's budget of intervals (:func:`ocp.spec.checks_collocation.mesh_budget`)."""
    system = task.system
    steps = math.floor((system.t_end - system.t_start) / system.dt + 0.5)
    return mesh_budget(opts, steps, sum(initial_intervals(task)))


def total_intervals(edges: list[np.ndarray]) -> int:
    return int(sum(e.size - 1 for e in edges))


@dataclass(frozen=True)
class IntervalErrors:
    """Newton's-law residual of one solution, per interval and on the output grid.

    Attributes
    ----------
    per_interval : ndarray, shape (N,)
        Largest |residual| (N or N·m) at the interval's midpoints and output samples.
    output : float
        Largest |residual| on the output grid (N or N·m).
    worst_time : float
        Where the largest per-interval residual is (s).
    scale : float
        The force scale the residuals are measured against (N): the largest contact force at
        the samples or the largest weight, as the nominal's ``equilibrium_relative``.
    """

    per_interval: np.ndarray
    output: float
    worst_time: float
    scale: float

    @property
    def worst(self) -> float:
        return float(np.max(self.per_interval)) if self.per_interval.size else 0.0


def _unit_midpoints(tr) -> np.ndarray:
    """Unit times halfway between consecutive nodes 0, τ_1..τ_d (and 1 when τ_d < 1)."""
    nodes = np.unique(np.r_[0.0, tr.coef.tau[1:], 1.0])
    return 0.5 * (nodes[:-1] + nodes[1:])


def interval_errors(dae, tr, w: np.ndarray, t_out: np.ndarray) -> IntervalErrors:
    """The residual of Newton's law of every equation row (the leader's row is its force, not an
    equation) of the solution ``w`` on ``tr``'s mesh: see :class:`IntervalErrors`."""
    mids = _unit_midpoints(tr)
    i_out = tr.interval_of(t_out)
    i = np.r_[np.repeat(np.arange(tr.N), mids.size), i_out]
    tau = np.r_[np.tile(mids, tr.N), np.clip((t_out - tr.t_mesh[i_out]) / tr.h[i_out], 0.0, 1.0)]
    t = tr.t_mesh[i] + tr.h[i] * tau
    traj = Trajectories(dae, tr, w, t, interval=i, tau=tau)  # one evaluation: midpoints, then the grid
    R = np.abs(traj.R[:, dae.L.eq_rows])
    r = np.max(np.where(np.isnan(R), np.inf, R), axis=1) if R.shape[1] else np.zeros(t.size)
    per_interval = np.zeros(tr.N)
    np.maximum.at(per_interval, i, r)
    Fc = np.abs(traj.Fc[np.isfinite(traj.Fc)])
    scale = max(float(Fc.max()) if Fc.size else 0.0, float(np.abs(dae.model.G).max()), 1e-300)
    r_out = r[t.size - t_out.size:]
    return IntervalErrors(per_interval, float(np.max(r_out)) if r_out.size else 0.0,
                          float(t[int(np.argmax(r))]) if r.size else 0.0, scale)


def residual_order(dae, degree: int = 3) -> float:
    """The exponent the split assumes: ``RESIDUAL_ORDER`` (for degree 3; ``degree`` otherwise) when
    some unknown node's rate enters Newton's law, ``POSITION_ORDER_GAIN`` more when none does."""
    base = RESIDUAL_ORDER if degree == 3 else float(degree)
    return base + (0.0 if np.any(np.asarray(dae.L.order) >= 1) else POSITION_ORDER_GAIN)


def refine(tr, errors: IntervalErrors, tol: float, order: float | None = None) -> list[np.ndarray]:
    """The mesh of ``tr`` with every interval whose residual exceeds ``TARGET·tol`` (``tol``
    relative to the force scale) split into equal parts, as many as
    ``(residual/(TARGET·tol·scale))^(1/order)`` (times a safety factor, 2 to ``MAX_SPLIT``; ``order``
    default ``RESIDUAL_ORDER``, see :func:`residual_order`; the horizon's first interval with
    ``START_ORDER``).

    Returns
    -------
    list of ndarray
        Per phase, its new mesh points (s).
    """
    edges, limit = [], TARGET * tol * errors.scale
    order = RESIDUAL_ORDER if order is None else order
    for i, ph in enumerate(tr.problem.phases):
        ks = np.flatnonzero(tr.phase_of == i)
        pts = [np.array([tr.t_mesh[ks[0]]])]
        for k in ks:
            e = errors.per_interval[k]
            parts = 1
            if not np.isfinite(e):
                parts = MAX_SPLIT
            elif e > limit:
                q = min(START_ORDER, order) if k == 0 else order
                parts = int(min(MAX_SPLIT, max(2, math.ceil(SAFETY * (e / limit) ** (1.0 / q)))))
            pts.append(np.linspace(tr.t_mesh[k], tr.t_mesh[k + 1], parts + 1)[1:])
        e = np.concatenate(pts)
        e[0], e[-1] = ph.t0, ph.t1
        edges.append(e)
    return edges


def worst_phase(tr, errors: IntervalErrors) -> tuple[str, float, float]:
    """(name, largest residual (N or N·m), its interval's midpoint (s)) of the phase that needs more mesh."""
    k = int(np.argmax(errors.per_interval))
    return (tr.problem.phases[tr.phase_of[k]].name, float(errors.per_interval[k]),
            float(tr.t_mesh[k] + 0.5 * tr.h[k]))
