"""Measures of any nominal of a system with ``forces: distributed`` phases, one problem for every method.

- :func:`squeeze_deviation`: the load distribution's objective (N²·s), read from a nominal's own
  columns; the collocation's ``internal_force`` term with W = 1;
- :func:`on_own_motion`: the per-sample QP of :mod:`ocp.distribution` on a nominal's own node and
  arm motion (its optimum: what no nominal within the limits on that motion can beat);
- :func:`rate_consistency`: whether a nominal's accelerations are the time derivatives of its
  rates, nodes and joints (the torques (259) take them as given).

``ocp compare`` and ``benchmarks/distribution.py`` report all three for both nominals.
"""
from __future__ import annotations

import numpy as np

from ocp.distribution import Distribution, distribute
from ocp.model.system import System

__all__ = ["on_own_motion", "rate_consistency", "squeeze_deviation"]


def on_own_motion(system: System, nominal) -> dict[str, Distribution]:
    """The per-sample QP of every distributed phase on the node and arm motion of any nominal of
    ``system`` with joint columns (ŵ_f from that nominal's end of gripping).

    A nominal whose forces are feasible for the QP on its own motion (every torque (259) from
    its own q, q̇, q̈ within the limits) cannot deviate less, sample by sample, than the QP's
    optimum there: the two are one problem.  A method that reaches less takes accelerations
    that are not the rates of its velocities (see :func:`rate_consistency`): the inertial torque
    τ₀ = RNEA(q, q̇, q̈) of its joint columns is then not that of a motion the arms make (the
    collocation's optimal mode with ``joint_space`` did with q algebraic; it now carries q̇ as a
    state, :mod:`ocp.methods.collocation.joints`).
    """
    return {system.phases[i].name: distribute(system, nominal, i) for i in system.distributed}


def squeeze_deviation(system: System, nominal) -> dict[str, float]:
    """∫ Σ_f (Q F_f − ŵ_f)ᵀ W (Q F_f − ŵ_f) dt over each distributed phase of any nominal of ``system``.

    The objective of the load distribution (twice the QP's, integrated by the trapezoidal rule on
    the nominal's grid) and, with W = 1, the collocation's ``internal_force`` term: ŵ_f is read from
    the nominal itself (the followers' object-frame wrenches at the phase's start, the end of
    gripping), so two nominals of the same system are measured alike.  N²·s (and (N·m)²·s).
    """
    space = system.space
    n = space.n
    W = np.diag(np.asarray(system.distribution.weights, float)[:n])
    out = {}
    for i in system.distributed:
        ph = system.phases[i]
        idx = np.flatnonzero((nominal.t >= ph.t0 - 1e-12) & (nominal.t <= ph.t1 + 1e-12))
        Yo = nominal.block("Y", system.object)
        dens = np.zeros(len(idx))
        for f in system.followers:
            F = nominal.block("F", f)
            w_hat = np.asarray(space.wrench_in_frame(space.frame(Yo[idx[0]])[1], F[idx[0]]), float).ravel()
            for m, k in enumerate(idx):
                e = np.asarray(space.wrench_in_frame(space.frame(Yo[k])[1], F[k]), float).ravel() - w_hat
                dens[m] += e @ W @ e
        out[ph.name] = float(np.trapezoid(dens, nominal.t[idx]))
    return out


def rate_consistency(system: System, nominal) -> dict[str, float]:
    """Largest |ẍ − d ẋ/dt| of a nominal, per node (``Y.<node>``: m/s² and rad/s², the largest
    coordinate) and per arm (``q.<arm>``: rad/s² or m/s²), d/dt by central differences on its
    grid, the samples next to a phase boundary left out (the rates of a phase may jump there).

    The torques (259) take q̈ (and, through the inverse kinematics (258), the nodes' Ÿ) as
    given: accelerations that are not the derivative of the rates carry an inertial torque no
    motion of the arm produces.  A nominal whose accelerations are derivatives measures the
    differences' truncation error, O(dt²).
    """
    t = nominal.t
    keep = ~nominal.boundary_mask(1.5 * float(np.min(np.diff(t))))
    keep[[0, -1]] = False
    out = {}

    def worst(rate, acc):
        return float(np.abs(acc - np.gradient(rate, t, axis=0))[keep].max(initial=0.0))

    for node in nominal.nodes:
        out[f"Y.{node}"] = worst(nominal.block("dY", node), nominal.block("ddY", node))
    for c in system.armed:
        if nominal.names(f"q.{c}."):
            dq, ddq = (np.column_stack([nominal.columns[n] for n in nominal.names(f"{k}.{c}.")])
                       for k in ("dq", "ddq"))
            out[f"q.{c}"] = worst(dq, ddq)
    return out
