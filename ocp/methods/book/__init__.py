"""The book's stepwise algorithms (sections 5.4.1–5.4.4) on a :class:`~ocp.model.task.Task`.

Everything comes from the task and its :class:`~ocp.model.system.System` (nodes, phases and
their signals, the output grid, the elastic model); the nominal records the system's spec name
and hash, those of the spec that asked for it.
"""
from __future__ import annotations

import time

from ocp.model.system import System
from ocp.model.task import Task
from ocp.results.columns import node_columns
from ocp.results.nominal import Meta, Nominal, Phase, Status, with_unit
from ocp.methods.book.solver import solve_arrays


def velocity_jumps(system: System, tol: float = 1e-9) -> list[str]:
    """Messages for phase boundaries where the prescribed pose's velocity jumps (m/s or rad/s).

    The book's own motion profile does this at T_d (a sine starting at full speed): the
    prescribed node then needs an impulse, and the accelerations at that instant are one-sided.
    """
    phases, out = system.phases, []
    who = "object" if system.conditions == "object" else f"leader {system.leader!r}"
    units = system.space.units("dY")
    for i in range(1, len(phases)):
        t = phases[i - 1].t1
        jump = phases[i].pose.evaluate([t], 1)[0] - phases[i - 1].pose.evaluate([t], 1)[0]
        for k, c in enumerate(system.coords):
            if abs(jump[k]) > tol:
                out.append(f"the prescribed {who} velocity {c} jumps by {with_unit(jump[k], units[k], '.6g')} "
                           f"at t = {t:g} s (phase {phases[i].name!r} starts moving)")
    return out


def solve_book(task: Task) -> Nominal:
    """Nominal of ``task`` by the book's method (joint columns are added by :mod:`ocp.pipeline`)."""
    tic = time.perf_counter()
    return nominal_of_arrays(task, solve_arrays(task), tic=tic)


def nominal_of_arrays(task: Task, arr: dict, timings: dict | None = None, tic: float | None = None) -> Nominal:
    """The book nominal of :func:`ocp.methods.book.solver.solve_arrays`' arrays (``timings``: more to record)."""
    tic = time.perf_counter() if tic is None else tic
    system = task.system
    cols, units = node_columns(system, arr["Y"], arr["nu"], arr["dnu"], arr["Fc"])
    phases = tuple(Phase(ph.name, ph.t0, ph.t1) for ph in system.phases)
    meta = Meta(
        method="book", status=Status.SOLVED, spec_name=system.name, spec_hash=system.hash,
        timings={**(timings or {}), **arr["timings"], "total": time.perf_counter() - tic},
        messages=tuple(velocity_jumps(system)),
    )
    return Nominal(
        t=arr["t"], columns=cols, units=units, phases=phases, space=system.space.name,
        nodes=(*system.contacts, system.object), contacts=system.contacts, meta=meta,
    )
