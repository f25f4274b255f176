"""Cross-field checks of the ``collocation:`` section, at load time like every other check.

Each names the YAML path and says what was expected.  The method still makes its own checks
where the answer needs the built model (an arm redundant for its closure rows in the plane, a
problem that turns out not to be linear-quadratic for proxqp); everything that can be decided
from the spec alone is decided here.
"""
from __future__ import annotations

import math

from ocp.errors import SpecError
from ocp.core.space import Space
from ocp.spec.solvers import SOLVERS, auto_solver, check_solver_options
from ocp.spec.model import Spec
from ocp.spec.options import OBJECTIVE_TERMS, ObjectiveTerm


def check_collocation(spec: Spec) -> None:
    """Every check of ``spec.collocation`` against the rest of the spec; the first failure raises."""
    opts = spec.collocation
    phases = [ph.name for ph in spec.phases]
    for i, b in enumerate(opts.bounds):
        where = f"collocation.bounds[{i}]"
        if b.contact not in spec.contact_names:
            raise SpecError(f"{where}.contact", f"expected one of the contacts {list(spec.contact_names)}, got {b.contact!r}")
        if b.coord not in spec.coords:
            raise SpecError(f"{where}.coord", f"expected one of {list(spec.coords)} (space {spec.space}), got {b.coord!r}")
        for k, p in enumerate(b.phases or ()):
            if p not in phases:
                raise SpecError(f"{where}.phases[{k}]", f"expected one of the phases {phases}, got {p!r}")
    if opts.free_phases is not None:
        if opts.mode != "optimal":
            raise SpecError("collocation.free_phases", "free follower forces exist only in mode: optimal; "
                                                       f"expected no free_phases with mode: {opts.mode}")
        for k, p in enumerate(opts.free_phases):
            if p not in phases:
                raise SpecError(f"collocation.free_phases[{k}]", f"expected one of the phases {phases}, got {p!r}")
    _objective(spec)
    _solver(spec)
    _mesh(spec)
    if opts.joint_space and not any(c.arm is not None for c in spec.contacts):
        raise SpecError("collocation.joint_space", "expected at least one contact with an 'arm:' (the joints are the "
                                                   "NLP unknowns), none has one")
    check_solver_options(opts.chosen_solver, opts.solver_options)


def free_flags(phases, opts) -> list[bool]:
    """Per phase (anything with ``name``, ``kind`` and ``forces``: a spec's or a System's): are the
    follower forces free unknowns of the NLP?  Only in optimal mode: the phases
    ``opts.free_phases`` names (default: every motion phase), and every ``coordinated`` phase (the
    optimizer, not Stage 1, chooses its forces there)."""
    if opts.mode != "optimal":
        return [False] * len(phases)
    if opts.free_phases is not None:
        return [ph.name in opts.free_phases or ph.forces == "coordinated" for ph in phases]
    return [ph.kind == "motion" or ph.forces == "coordinated" for ph in phases]


def free_phases(spec: Spec) -> list[bool]:
    """Per phase of a spec: are the follower forces free unknowns (:func:`free_flags`)?"""
    return free_flags(spec.phases, spec.collocation)


def _objective(spec: Spec) -> None:
    opts, obj = spec.collocation, spec.collocation.objective
    if obj.active and opts.mode != "optimal":
        raise SpecError("collocation.objective", f"an objective is minimized only in mode: optimal; expected no "
                                                 f"weights with mode: {opts.mode}")
    for term in OBJECTIVE_TERMS.values():
        if getattr(obj, term.name) > 0:
            _term_needs(spec, term)
    if opts.mode == "optimal" and not obj.active:
        raise SpecError("collocation.objective", "mode: optimal minimizes an objective; expected at least one positive "
                                                 f"weight ({', '.join(OBJECTIVE_TERMS)})")


_ORDINAL = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth"}


def _term_needs(spec: Spec, term: ObjectiveTerm) -> None:
    """The checks a weighted term declares (:class:`~ocp.spec.options.TermNeeds`); the first failure raises."""
    opts, needs, where = spec.collocation, term.needs, f"collocation.objective.{term.name}"
    if needs.joint_space and not opts.joint_space:
        raise SpecError(where, f"{needs.joint_space}; expected joint_space: true or no {term.name} weight")
    if opts.degree < needs.min_degree:
        order = _ORDINAL.get(needs.min_degree, f"order-{needs.min_degree}")
        raise SpecError(where, f"the {order} derivative of a degree-{opts.degree} polynomial is zero; expected "
                               f"collocation.degree >= {needs.min_degree} for a {term.name} weight")
    if needs.gripping_phase:
        free = free_phases(spec)
        if not any(ph.kind == "gripping" and not f for ph, f in zip(spec.phases, free)):
            raise SpecError(where, f"{needs.gripping_phase}; expected one (not in free_phases)")


def _solver(spec: Spec) -> None:
    opts = spec.collocation
    # bounds and joint limits do not choose a feasibility solution (its equations are square):
    # newton checks them on its solution and names each violated one
    asked = SOLVERS.get(opts.solver)  # None for auto
    if asked is not None and opts.mode not in asked.modes:
        fallback = auto_solver(opts.mode, {})
        raise SpecError("collocation.solver", f"{asked.name} {asked.modes_reason}; expected mode: "
                                              f"{' or '.join(asked.modes)} (or solver: {fallback} or auto)")
    if opts.hessian == "equality" and opts.derivatives != "interval":
        raise SpecError("collocation.hessian", "the equality-rows Hessian is built from the interval derivatives; "
                                               "expected derivatives: interval with hessian: equality")
    if not SOLVERS[opts.chosen_solver].hessian_choice and opts.hessian != "exact":
        raise SpecError("collocation.hessian", f"the Hessian is a choice of "
                                               f"{' or '.join(n for n, s in SOLVERS.items() if s.hessian_choice)}'s only; "
                                               f"expected hessian: exact with solver {opts.chosen_solver} (mode {opts.mode})")
    if asked is not None and asked.linear_quadratic and (Space.of(spec.space).rotation_dim or opts.joint_space):
        what = "joint_space (arm kinematics)" if opts.joint_space else f"space {spec.space} (rotations)"
        others = [n for n, s in SOLVERS.items() if not s.linear_quadratic]
        raise SpecError("collocation.solver", f"{asked.name} solves linear-quadratic problems only, and {what} makes the "
                                              f"collocation problem nonlinear; expected {', '.join(others[:-1])} or {others[-1]}")


# The book's Step 3 rule for the starting mesh (intervals, not output samples): enough for the
# fastest oscillation and every spline piece; the refinement adds the rest where it is needed.
POINTS_PER_PERIOD = 32
INTERVALS_PER_SEGMENT = 2
# 16, not fewer: from fewer intervals a phase's residual is not yet in its asymptotic order (the
# damped book example's lifting from 4: benchmarks/RESULTS.md, "Measurements behind the code's
# choices"), and the refinement's prediction then needs a third solve
MIN_INTERVALS_PER_PHASE = 16


def _phase_profiles(phase) -> list:
    profiles = list(phase.trajectory.given().values())
    if not isinstance(phase.forces, str):
        for fp in phase.forces.values():
            profiles += list(fp.given().values())
    for cp in (phase.positions or {}).values():
        profiles += list(cp.given().values())
    return profiles


def phase_intervals(t0: float, t1: float, dt: float, profiles) -> int:
    """Intervals of one phase at the adaptive mesh's start: at least ``POINTS_PER_PERIOD`` per
    period of any sine profile of the phase, ``INTERVALS_PER_SEGMENT`` per piece of a table's
    spline (no more than the phase's output steps: a table sampled on the output grid), and
    ``MIN_INTERVALS_PER_PHASE``.  The one rule, for a spec here and for a task in
    :mod:`ocp.methods.collocation.mesh`."""
    n = MIN_INTERVALS_PER_PHASE
    steps = max(1, math.floor((t1 - t0) / dt + 0.5))
    for prof in profiles:
        if prof.kind == "sine":
            n = max(n, math.ceil(POINTS_PER_PERIOD * (t1 - t0) / prof.period - 1e-9))
        elif prof.kind == "table":
            i0, i1 = prof._pieces(t0, t1)
            n = max(n, min(INTERVALS_PER_SEGMENT * (i1 - i0), steps))
    return n


def initial_intervals(spec: Spec) -> list[int]:
    """Intervals per phase of the adaptive mesh's start (:func:`phase_intervals`)."""
    return [phase_intervals(t0, t1, spec.dt, _phase_profiles(ph)) for ph, (t0, t1) in zip(spec.phases, spec.phase_times())]


# The default budget's floor on a coarse output grid (dt): this many starting meshes, up to
# DEFAULT_BUDGET_FLOOR intervals (what a spatial joint-space problem affords in the memory budget).
DEFAULT_BUDGET_STARTS = 64
DEFAULT_BUDGET_FLOOR = 512


def mesh_budget(opts, steps: int, start: int) -> int:
    """The adaptive mesh's budget of intervals: ``opts.mesh_max_intervals``; by default one per
    output step (``steps``), and at least ``DEFAULT_BUDGET_STARTS`` starting meshes (``start``
    intervals each) up to ``DEFAULT_BUDGET_FLOOR`` intervals."""
    if opts.mesh_max_intervals:
        return opts.mesh_max_intervals
    return max(1, steps, start, min(DEFAULT_BUDGET_STARTS * start, DEFAULT_BUDGET_FLOOR))


def max_mesh_intervals(spec: Spec, opts=None) -> int:
    """:func:`mesh_budget` of a spec, with ``opts`` (default: the spec's collocation options)."""
    steps = math.floor((spec.t_end - spec.t_start) / spec.dt + 0.5)
    return mesh_budget(spec.collocation if opts is None else opts, steps, sum(initial_intervals(spec)))


def _mesh(spec: Spec) -> None:
    opts = spec.collocation
    if opts.mesh == "adaptive" and opts.intervals:
        raise SpecError("collocation.intervals", "the adaptive mesh chooses its own intervals; expected no intervals "
                                                 "with mesh: adaptive (or mesh: fixed)")
    if opts.mesh_kind != "adaptive":
        return
    start, most = sum(initial_intervals(spec)), max_mesh_intervals(spec)
    if start > most:
        raise SpecError("collocation.mesh_max_intervals", f"expected room for the adaptive mesh's start of {start} intervals (32 per period of "
                               f"the fastest sine, 2 per table piece, {MIN_INTERVALS_PER_PHASE} per phase), got a budget of {most} intervals")
