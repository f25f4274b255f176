"""The book's stepwise algorithms (sections 5.4.1–5.4.4)."""
from __future__ import annotations

import time

from ..columns import node_columns
from ..elastic import build
from ..nominal import Meta, Nominal, Phase, Status
from ..spec import Spec
from .solver import solve_arrays


def solve(spec: Spec, model=None) -> Nominal:
    """Nominal of ``spec`` by the book's method (joint columns are added by :mod:`ocp.solve`)."""
    tic = time.perf_counter()
    model = build(spec) if model is None else model
    t_build = time.perf_counter() - tic
    arr = solve_arrays(spec, model)
    cols, units = node_columns(model, arr["Y"], arr["nu"], arr["dnu"], arr["Fc"])
    phases = tuple(Phase(ph.name, t0, t1) for ph, (t0, t1) in zip(spec.phases, spec.phase_times()))
    meta = Meta(
        method="book", status=Status.SOLVED, spec_name=spec.name, spec_hash=spec.hash,
        timings={"build": t_build, **arr["timings"], "total": time.perf_counter() - tic},
    )
    return Nominal(
        t=arr["t"], columns=cols, units=units, phases=phases, space=spec.space,
        nodes=(*spec.contact_names, spec.object.name), contacts=spec.contact_names, meta=meta,
    )
