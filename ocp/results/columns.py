"""From stacked arrays (internal node order) to named nominal columns, and the equilibrium check.

Shared by every method, so that the book and the collocation nominals carry the same columns
and the same independently recomputed residual.  Both read the :class:`~ocp.model.system.System`
(its node orders and space) or the :class:`~ocp.model.task.Task`, nothing of the spec.
"""
from __future__ import annotations

import numpy as np

from ocp.core.space import UNITS
from ocp.model.system import System
from ocp.model.task import Task


def node_columns(system: System, Y, nu, dnu, Fc) -> tuple[dict, dict]:
    """Columns ``Y.<node>.<coord>``, ``dY`` (twists), ``ddY`` (twist rates), ``F.<contact>.<coord>``.

    ``Y``, ``nu``, ``dnu`` (N, n·nodes) and ``Fc`` (N, n·contacts) are stacked in the internal
    order; the nodes are written in the spec's order (contacts as listed, then the object).
    """
    model, rotational = system.model, system.space.rotational
    cols, units = {}, {}
    order = [*system.contacts, system.object]
    for kind, arr in (("Y", Y), ("dY", nu), ("ddY", dnu)):
        for nm in order:
            sl = model.slice(nm)
            for k, c in enumerate(system.coords):
                key = f"{kind}.{nm}.{c}"
                cols[key] = np.ascontiguousarray(arr[:, sl.start + k])
                units[key] = UNITS[kind][rotational[k]]
    for nm in system.contacts:
        sl = model.slice(nm)
        for k, c in enumerate(system.coords):
            key = f"F.{nm}.{c}"
            cols[key] = np.ascontiguousarray(Fc[:, sl.start + k])
            units[key] = UNITS["F"][rotational[k]]
    return cols, units


def stacked(system: System, nominal, kind: str) -> np.ndarray:
    """(N, n·nodes) array of a kind (Y, dY, ddY) from a Nominal, internal order."""
    return np.hstack([nominal.block(kind, nm) for nm in system.names])


# Keys of :func:`equilibrium_residual` that are scales a residual is measured against, not residuals.
SCALES = ("force_scale",)


def newton_rows(task: Task, nominal) -> np.ndarray:
    """(N, size) Newton residual of every node from the nominal's columns and the task's reference."""
    Y, nu, dnu = (stacked(task.system, nominal, k) for k in ("Y", "dY", "ddY"))
    Fc = np.hstack([nominal.block("F", nm) for nm in task.model.names[:-1]])
    return task.residual_on(Y, nu, dnu, Fc, *task.reference_on(nominal.t))


def equilibrium_residual(task: Task, nominal) -> dict:
    """Newton's law of every node recomputed from the nominal's columns and the task's reference.

    Returns the worst absolute residual ``equilibrium_max`` (N or N·m), the node where it is,
    the scale ``force_scale`` (N: the largest force in the nominal or the largest weight) and
    their ratio ``equilibrium_relative``.
    """
    model, n = task.model, task.n
    R = newton_rows(task, nominal)
    # on a support the object's row is the support's force (ocp.results.support), not an equation
    supported = np.isin(task.phase_of(nominal.t), [ph.index for ph in task.system.phases if ph.supported])
    obj = model.slice(task.system.object)
    R[np.ix_(supported, np.arange(obj.start, obj.stop))] = 0.0
    Fc = np.hstack([nominal.block("F", nm) for nm in model.names[:-1]])
    scale = max(np.abs(Fc).max(), np.abs(model.G).max(), 1e-300)
    worst = int(np.unravel_index(np.argmax(np.abs(R)), R.shape)[1])
    return {
        "equilibrium_max": float(np.abs(R).max()),
        "equilibrium_relative": float(np.abs(R).max() / scale),
        "equilibrium_worst_node": model.names[worst // n],
        "force_scale": float(scale),
    }
