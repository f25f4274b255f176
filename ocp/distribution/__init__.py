"""Load distribution (``forces: distributed``): the follower forces of a task's distributed phases,
chosen by the per-sample QP (:mod:`ocp.distribution.qp`) and, where a bound binds, by the
whole-horizon second stage (:mod:`ocp.distribution.horizon`, its forces smooth in time and at rest
at the end: :mod:`ocp.distribution.smoothing`), handed back as a force schedule
(:mod:`ocp.distribution.schedule`) that a :class:`~ocp.model.task.Task` takes.

Nothing is rewritten: the system, and the spec name and hash its nominals record, stay those of
the spec that asked.  The QP's names are re-exported here (one definition, in
:mod:`ocp.distribution.qp`).
"""
from __future__ import annotations

import numpy as np

from ocp.distribution.horizon import meet_torque_limits
from ocp.distribution.qp import (
    Distribution,
    PhaseQP,
    SampleQP,
    distribute,
    effort_limits,
    object_equation,
)
from ocp.distribution.schedule import follower_forces
from ocp.model.task import ForceSchedule, Task

ACTIVE = 1e-6  # a per-sample multiplier above this: a bound binds (Distribution.active's default)

__all__ = ["Distribution", "PhaseQP", "SampleQP", "distribute", "distributed_forces", "effort_limits",
           "follower_forces", "object_equation"]


def distributed_forces(task: Task, solve_nominal) -> tuple[ForceSchedule, dict[int, Distribution]]:
    """The force schedule of every distributed phase of ``task``'s system, by :func:`distribute`.

    Parameters
    ----------
    task : Task
        Without a schedule: its distributed phases read as ``coordinated``.
    solve_nominal : callable
        ``(task) -> nominal with joint columns``: the book with the arms' IK, called once on
        ``task`` itself, then by the second stage on the task with the chosen forces.

    Returns
    -------
    schedule : ForceSchedule
        ``{phase index: {follower: FollowerForce}}``, for ``task.with_forces``.
    distributions : dict of int to Distribution

    Notes
    -----
    The per-sample QP sees the starting motion; the written nominal's nodes and arms move with
    the chosen forces (the connections' compliance), and the inertial torque of that motion can
    take a torque from its limit past it; and where a bound binds, the per-sample active set switches
    from sample to sample, so the forces chatter.  Where a bound of the per-sample QP is active or
    a QP torque comes within 1 % of its limit, the second stage
    (:func:`ocp.distribution.horizon.meet_torque_limits`) re-solves the phase over all its samples
    on the written motion, its forces smooth functions of time (:mod:`ocp.distribution.smoothing`),
    until the written torques keep their limits.
    """
    system = task.system
    nominal = solve_nominal(task)
    schedule, dists = {}, {}
    for i in system.distributed:
        d = distribute(system, nominal, i)
        schedule[i] = follower_forces(system, i, d)
        if np.any(np.abs(d.multipliers) > ACTIVE) or any(np.any(np.abs(tau) >= 0.99 * d.limits[c])
                                                         for c, tau in d.torques.items()):
            d, schedule[i] = meet_torque_limits(task.with_forces(dict(schedule)), i, d, solve_nominal)
        dists[i] = d
    return schedule, dists
