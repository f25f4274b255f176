"""The object's support (``object.support``): its force on the object, as nominal columns.

In a supported phase the object's Newton row is not an equation of the methods
(:mod:`ocp.model.pins`): the support carries whatever the row leaves, ``F_e0 − G_0`` plus the
object's inertia and damping forces.  So the support's force is that row, recomputed here from the
nominal's columns like the independent equilibrium check (:mod:`ocp.results.columns`), and
written as ``F_support.<coord>`` (world frame, the force and moment the support applies to the
object; zero outside the supported phases).  A support only pushes: where its vertical force is
below ``−PULL_TOL`` of the force scale the support would have to pull (hold the object down), and
the nominal is ``inaccurate`` with the phase, time and force named.
"""
from __future__ import annotations

import numpy as np

from ocp.core.space import UNITS
from ocp.model.task import Task
from ocp.results.nominal import Nominal, Status, with_unit

SUPPORT = "F_support"  # the columns: F_support.<coord>
PULL_TOL = 1e-9  # relative to the force scale


def support_force(task: Task, nominal, R: np.ndarray) -> np.ndarray:
    """(N, n) world force of the support on the object: the object's row of the Newton residual
    ``R`` (:func:`ocp.results.columns.equilibrium_residual`'s, N rows) on supported samples, else 0."""
    model = task.model
    on = np.isin(task.phase_of(nominal.t), [ph.index for ph in task.system.phases if ph.supported])
    out = np.zeros((len(nominal.t), model.n))
    out[on] = R[on][:, model.slice(task.system.object)]
    return out


def with_support(task: Task, nominal: Nominal, S: np.ndarray, scale: float) -> Nominal:
    """``nominal`` with the support's columns ``F_support.<coord>`` (``S`` from :func:`support_force`)
    and, where the support would pull, status ``inaccurate`` and a message."""
    system = task.system
    space = system.space
    cols = {f"{SUPPORT}.{c}": np.ascontiguousarray(S[:, k]) for k, c in enumerate(system.coords)}
    units = {f"{SUPPORT}.{c}": UNITS["F"][space.rotational[k]] for k, c in enumerate(system.coords)}
    out = nominal.with_columns(cols, units)
    Fz = S[:, space.vertical]
    k = int(np.argmin(Fz))
    if Fz[k] >= -PULL_TOL * scale:
        return out
    phase = system.phases[int(task.phase_of([nominal.t[k]])[0])].name
    msg = (f"support pulls: the object's support would have to hold it down with {with_unit(-Fz[k], 'N', '.6g')} "
           f"at t = {nominal.t[k]:.6g} s (phase {phase!r}); a support only pushes")
    status = Status.INACCURATE if out.meta.status is Status.SOLVED else out.meta.status
    return out.with_meta(status=status, messages=(*out.meta.messages, msg))
