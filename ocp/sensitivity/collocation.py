"""The collocation nominal's node-column sensitivities (see :mod:`ocp.collocation.sensitivity`)."""
from __future__ import annotations

import numpy as np

from ..columns import node_columns
from ..errors import SolveError
from ..parameters import Parameters
from ..spec import Spec
from ..trajectory import grid


def collocation_sensitivities(spec: Spec, theta: Parameters, **options):
    """(nominal, ∂columns/∂θ as (M, k) arrays, units): the NLP solved with ``theta`` as its parameters.

    Raises
    ------
    SolveError
        The collocation failed (as :func:`ocp.collocation.solve_collocation`).
    """
    from ..collocation.method import nominal_of, run
    from ..collocation.rates import signal_jet_jacobian
    from ..collocation.sensitivity import node_sensitivities, solution_sensitivity

    from ..solve import checked

    r = run(spec, parameters=theta, **options)
    nominal = checked(spec, r.dae.model, nominal_of(r), "collocation", joints=False)  # as ocp solve checks it
    if not nominal.meta.status.ok:
        raise SolveError(f"collocation ended {nominal.meta.status.value!r}: no sensitivities of an unsolved nominal",
                         partial=nominal, status=nominal.meta.status)
    dpar = r.tr.parameter_jacobian()
    dw = solution_sensitivity(r, dpar)
    t, _ = grid(spec)
    k = len(theta)
    d = node_sensitivities(r, t, dw, lambda i, tm: signal_jet_jacobian(r.dae, i, tm), np.eye(k))
    model = r.dae.model
    columns, units = {}, {}
    for j in range(k):
        cols, u = node_columns(model, d["Y"][j], d["nu"][j], d["dnu"][j], d["Fc"][j])
        for c, v in cols.items():
            columns.setdefault(c, np.zeros((t.size, k)))[:, j] = v
        units.update(u)
    return nominal, columns, units
