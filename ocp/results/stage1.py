"""Stage 1 of a nominal, sampled: the quasi-static motion of the coordinated phases and its forces.

For every motion phase whose follower forces are ``coordinated``, the book's Stage 1
(:mod:`ocp.model.stage1`) of the nominal's own end-of-gripping state (its samples at the end of
the latest gripping phase) on the nominal's output grid of that phase: every node's ``Y``,
``dY`` and ``ddY`` and every contact's world force ``F``, named and in the units of the
nominal's columns.  It is a :class:`~ocp.results.nominal.Nominal` of its own (the coordinated
phases only), carried as ``nominal.stage1`` and written as ``stage1.csv`` in a run.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ocp.model.stage1 import JET
from ocp.model.task import Task
from ocp.results.nominal.result import Nominal


def stage1_of(task: Task, nominal: Nominal) -> Nominal | None:
    """The Stage 1 of ``nominal`` (see the module docstring), or None without a coordinated phase."""
    phases = [ph for ph in task.phases if ph.source == "coordinated" and ph.moving]
    if not phases:
        return None
    model, system, n = task.model, task.system, task.n
    coords = nominal.coords
    t = nominal.t
    tol = 1e-9 * max(1.0, abs(float(t[-1])))
    times, blocks = [], []
    for ph in phases:
        grip = [q for q in task.phases[:ph.index] if q.kind == "gripping"][-1]
        k_end = int(np.argmin(np.abs(t - grip.t1)))
        Ys = np.concatenate([[nominal[f"Y.{nm}.{c}"][k_end] for c in coords] for nm in model.names])
        Fs = np.concatenate([[nominal[f"F.{nm}.{c}"][k_end] for c in coords] for nm in system.followers])
        tm = t[(t >= ph.t0 - tol) & (t <= ph.t1 + tol)]
        if times and tm.size and tm[0] <= times[-1][-1] + tol:
            tm = tm[1:]  # a boundary shared with the previous coordinated phase, once
        if not tm.size:
            continue
        jet = np.vstack([ph.pose.evaluate(tm, r).T for r in range(JET)])
        f = task.stage1_function(ph.index).map(tm.size)
        out = f(Ys, Fs, jet, np.asarray(ph.reference, float))
        times.append(tm)
        blocks.append([np.asarray(o).T for o in out[:4]])
    if not times:
        return None
    tt = np.concatenate(times)
    Y, dY, ddY, Fc = (np.vstack([b[k] for b in blocks]) for k in range(4))
    contacts = model.names[:-1]
    columns = {}
    for kind, arr in (("Y", Y), ("dY", dY), ("ddY", ddY)):
        for nm in nominal.nodes:
            j = model.names.index(nm)
            columns.update({f"{kind}.{nm}.{c}": arr[:, n * j + i] for i, c in enumerate(coords)})
    for nm in nominal.contacts:
        j = contacts.index(nm)
        columns.update({f"F.{nm}.{c}": Fc[:, n * j + i] for i, c in enumerate(coords)})
    names = {p.name for p in phases}
    return Nominal(t=tt, columns=columns, units={k: nominal.units[k] for k in columns},
                   phases=tuple(p for p in nominal.phases if p.name in names), space=nominal.space,
                   nodes=nominal.nodes, contacts=nominal.contacts, meta=nominal.meta)


def with_stage1(task: Task, nominal: Nominal) -> Nominal:
    """``nominal`` carrying its Stage 1 (:func:`stage1_of`) as ``nominal.stage1``."""
    return dataclasses.replace(nominal, stage1=stage1_of(task, nominal))
