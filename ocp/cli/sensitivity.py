"""The sensitivities of a spec, as ``ocp sensitivity`` computes them: the spec's boundary.

The spec leaves become parameters (:func:`ocp.spec.parameters.parameters_of`), the method gives
the nominal and the derivatives of its node columns by its own differentiation
(:meth:`ocp.methods.Method.sensitivities`), the arms' joints are added, and from there on it is
the outputs' work on the System (:mod:`ocp.outputs.sensitivity`): the joints' derivatives and
the :class:`~ocp.outputs.sensitivity.Sensitivity` that ranks them.
"""
from __future__ import annotations

import time

from ocp.results.nominal import Nominal
from ocp.outputs.sensitivity import Sensitivity, delta_of

__all__ = ["sensitivities"]


def sensitivities(spec, wrt, method: str = "collocation", delta: float = 0.1, joints: bool = True,
                  **options) -> tuple[Nominal, Sensitivity]:
    """The nominal of ``spec`` and its sensitivities to the spec leaves ``wrt`` (paths).

    Raises
    ------
    SpecError
        A path that is not a parameter (named), an unknown method, or an option the method does
        not take (:meth:`ocp.methods.Method.check`).
    ModelError
        A spec with ``forces: distributed`` phases (their QPs are not differentiated).
    SolveError
        The nominal could not be computed (as :func:`ocp.pipeline.solve`).
    """
    from ocp import methods
    from ocp.errors import ModelError
    from ocp.outputs.sensitivity.joints import with_joint_derivatives
    from ocp.pipeline import add_joints, node_sensitivities, system_of
    from ocp.spec.parameters import parameters_of

    m = methods.get(method)
    m.check(options)
    theta = parameters_of(spec, list(wrt))
    if any(ph.forces == "distributed" for ph in spec.phases):
        raise ModelError("sensitivities of a spec with 'forces: distributed' phases are not available: the "
                         "per-sample load-distribution QPs are not differentiated")
    tic = time.perf_counter()
    nominal, columns, units = node_sensitivities(spec, m.name, theta, **options)
    t_nodes = time.perf_counter() - tic
    if joints and any(c.arm is not None for c in spec.contacts):
        system = system_of(spec)
        nominal = add_joints(system, nominal)
        columns, units = with_joint_derivatives(system, nominal, columns, units, theta)
    timings = {"nodes": t_nodes, "total": time.perf_counter() - tic}
    return nominal, Sensitivity(nominal.t, theta, delta_of(theta, delta), columns, units, m.name, timings)
