"""From stacked arrays (internal node order) to named nominal columns, and the equilibrium check.

Shared by every method, so that the book and the collocation nominals carry the same columns
and the same independently recomputed residual.
"""
from __future__ import annotations

import numpy as np

from ocp.model.elastic import ElasticModel
from ocp.core.space import UNITS
from ocp.model.task import Task

def node_columns(model: ElasticModel, Y, nu, dnu, Fc) -> tuple[dict, dict]:
    """Columns ``Y.<node>.<coord>``, ``dY`` (twists), ``ddY`` (twist rates), ``F.<contact>.<coord>``.

    Nodes are written in spec order (contacts as listed, then the object).
    """
    spec, rotational = model.spec, model.space.rotational
    cols, units = {}, {}
    order = [*spec.contact_names, spec.object.name]
    for kind, arr in (("Y", Y), ("dY", nu), ("ddY", dnu)):
        for nm in order:
            sl = model.slice(nm)
            for k, c in enumerate(spec.coords):
                key = f"{kind}.{nm}.{c}"
                cols[key] = np.ascontiguousarray(arr[:, sl.start + k])
                units[key] = UNITS[kind][rotational[k]]
    for nm in spec.contact_names:
        sl = model.slice(nm)
        for k, c in enumerate(spec.coords):
            key = f"F.{nm}.{c}"
            cols[key] = np.ascontiguousarray(Fc[:, sl.start + k])
            units[key] = UNITS["F"][rotational[k]]
    return cols, units


def stacked(model: ElasticModel, nominal, kind: str) -> np.ndarray:
    """(N, n·nodes) array of a kind (Y, dY, ddY) from a Nominal, internal order."""
    return np.hstack([nominal.block(kind, nm) for nm in model.names])


# Keys of :func:`equilibrium_residual` that are scales a residual is measured against, not residuals.
SCALES = ("force_scale",)


def equilibrium_residual(task: Task, nominal) -> dict:
    """Newton's law of every node recomputed from the nominal's columns and the task's reference.

    Returns the worst absolute residual ``equilibrium_max`` (N or N·m), the node where it is,
    the scale ``force_scale`` (N: the largest force in the nominal or the largest weight) and
    their ratio ``equilibrium_relative``.
    """
    model, n = task.model, task.n
    Y, nu, dnu = (stacked(model, nominal, k) for k in ("Y", "dY", "ddY"))
    Fc = np.hstack([nominal.block("F", nm) for nm in model.names[:-1]])
    R = task.residual_on(Y, nu, dnu, Fc, *task.reference_on(nominal.t))
    scale = max(np.abs(Fc).max(), np.abs(model.G).max(), 1e-300)
    worst = int(np.unravel_index(np.argmax(np.abs(R)), R.shape)[1])
    return {
        "equilibrium_max": float(np.abs(R).max()),
        "equilibrium_relative": float(np.abs(R).max() / scale),
        "equilibrium_worst_node": model.names[worst // n],
        "force_scale": float(scale),
    }
