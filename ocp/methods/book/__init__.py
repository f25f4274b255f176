"""The book's stepwise algorithms (sections 5.4.1–5.4.4)."""
from __future__ import annotations

import time

from ocp.results.columns import node_columns
from ocp.model.elastic import build
from ocp.results.nominal import Meta, Nominal, Phase, Status, with_unit
from ocp.core.space import Space
from ocp.spec import Spec
from ocp.spec.trajectory import pose_signals
from ocp.methods.book.solver import solve_arrays


def velocity_jumps(spec: Spec, tol: float = 1e-9) -> list[str]:
    """Messages for phase boundaries where the prescribed pose's velocity jumps (m/s or rad/s).

    The book's own motion profile does this at T_d (a sine starting at full speed): the
    prescribed node then needs an impulse, and the accelerations at that instant are one-sided.
    """
    sigs, out = pose_signals(spec), []
    who = "object" if spec.conditions == "object" else f"leader {spec.leader!r}"
    units = Space.of(spec.space).units("dY")
    for i in range(1, len(sigs)):
        t = spec.phases[i - 1].t_end
        jump = sigs[i].evaluate([t], 1)[0] - sigs[i - 1].evaluate([t], 1)[0]
        for k, c in enumerate(spec.coords):
            if abs(jump[k]) > tol:
                out.append(f"the prescribed {who} velocity {c} jumps by {with_unit(jump[k], units[k], '.6g')} "
                           f"at t = {t:g} s (phase {spec.phases[i].name!r} starts moving)")
    return out


def solve_book(spec: Spec, model=None) -> Nominal:
    """Nominal of ``spec`` by the book's method (joint columns are added by :mod:`ocp.pipeline`)."""
    tic = time.perf_counter()
    model = build(spec) if model is None else model
    t_build = time.perf_counter() - tic
    return nominal_of_arrays(spec, model, solve_arrays(spec, model), {"build": t_build}, tic)


def nominal_of_arrays(spec: Spec, model, arr: dict, timings: dict | None = None, tic: float | None = None) -> Nominal:
    """The book nominal of :func:`ocp.methods.book.solver.solve_arrays`' arrays (``timings``: more to record)."""
    tic = time.perf_counter() if tic is None else tic
    t_build = (timings or {}).get("build", 0.0)
    cols, units = node_columns(model, arr["Y"], arr["nu"], arr["dnu"], arr["Fc"])
    phases = tuple(Phase(ph.name, t0, t1) for ph, (t0, t1) in zip(spec.phases, spec.phase_times()))
    meta = Meta(
        method="book", status=Status.SOLVED, spec_name=spec.name, spec_hash=spec.hash,
        timings={"build": t_build, **arr["timings"], "total": time.perf_counter() - tic},
        messages=tuple(velocity_jumps(spec)),
    )
    return Nominal(
        t=arr["t"], columns=cols, units=units, phases=phases, space=spec.space,
        nodes=(*spec.contact_names, spec.object.name), contacts=spec.contact_names, meta=meta,
    )
