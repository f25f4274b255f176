"""Load distribution (``forces: distributed``): the spec whose distributed phases' follower forces are
prescribed by the per-sample QP (:mod:`ocp.distribution.qp`) and, where a torque limit binds, by the
whole-horizon second stage (:mod:`ocp.distribution.horizon`).

The QP's names are re-exported here (one definition, in :mod:`ocp.distribution.qp`).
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
    with_forces,
)
from ocp.spec.model import Spec

__all__ = ["Distribution", "PhaseQP", "SampleQP", "distribute", "distributed_phases", "distributed_spec",
           "effort_limits", "object_equation", "with_forces"]


def distributed_phases(spec: Spec) -> list[int]:
    """Indices of the phases with ``forces: distributed``."""
    return [i for i, ph in enumerate(spec.phases) if ph.forces == "distributed"]


def distributed_spec(spec: Spec, solve_nominal):
    """``spec`` with every distributed phase's follower forces prescribed by :func:`distribute`.

    Parameters
    ----------
    spec : Spec
    solve_nominal : callable
        ``(spec) -> (model, nominal with joint columns)``: the book with the arms' IK, called
        once on ``spec`` itself (a distributed phase read as ``coordinated``).

    Returns
    -------
    spec : Spec
    distributions : dict of int to Distribution

    Notes
    -----
    The per-sample QP sees the starting motion; the written nominal's nodes and arms move with
    the chosen forces (the connections' compliance), and the inertial torque of that motion can
    take a torque from its limit past it.  Where a QP torque comes within 1 % of its limit, the
    second stage (:func:`ocp.distribution.horizon.meet_torque_limits`) re-solves the phase over
    all its samples on the written motion until the written torques keep their limits.
    """
    model, nominal = solve_nominal(spec)
    current, dists = spec, {}
    for i in distributed_phases(spec):
        d = distribute(spec, model, nominal, i)
        current = with_forces(current, i, d)
        if any(np.any(np.abs(tau) >= 0.99 * d.limits[c]) for c, tau in d.torques.items()):
            d, current = meet_torque_limits(spec, i, d, current, solve_nominal)
        dists[i] = d
    return current, dists
