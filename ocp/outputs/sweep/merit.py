"""The figures of merit of one nominal, the numbers a designer reads across a sweep.

All are maxima or minima over the whole time grid (s):

- ``max_tau.<arm>.<joint>``: max |τ| of a joint (N or N·m), and ``tau_ratio.<arm>.<joint>``,
  that maximum over the joint's effort limit (URDF, or the spec's override; empty when the
  limit is 0 or infinite);
- ``max_F.<contact>``: max of the Euclidean norm of the contact force's translational part (N);
- ``min_squeeze``: the least squeeze force (N) of any follower, the component of its force
  along the unit vector from the contact point to the object's mass centre,
  ``F_c · (p_o − p_c)/|p_o − p_c|``.  Positive when the follower pushes towards the object.
  A dot product of two vectors is the same in any frame, so this is also its value in the
  object frame;
- ``max_deviation``: the largest distance (m) of any node's position from the rigid transport
  (237) of its own end-of-gripping position by the prescribed motion, over the motion phases
  (:meth:`ocp.model.task.Task.reference_on` gives the prescribed pose and the end-of-gripping pose);
  0 without a motion phase.  It says how far the elastic network is deformed by the motion.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.core.maps import mapped
from ocp.model.system import System
from ocp.model.task import Task
from ocp.results.nominal import Nominal


def _torques(system: System, nom: Nominal) -> dict[str, float]:
    out = {}
    for name, arm in system.arms.items():
        if not nom.names(f"tau.{name}."):
            continue
        for j, joint in enumerate(arm.joint_names):
            peak = float(np.max(np.abs(nom[f"tau.{name}.{joint}"])))
            limit = float(arm.effort_limit[j])
            out[f"max_tau.{name}.{joint}"] = peak
            out[f"tau_ratio.{name}.{joint}"] = peak / limit if 0 < limit < math.inf else None
    return out


def _positions(nom: Nominal, node: str, dim: int) -> np.ndarray:
    return nom.block("Y", node)[:, :dim]


def _forces(system: System, nom: Nominal, dim: int) -> dict[str, float]:
    return {f"max_F.{nm}": float(np.max(np.linalg.norm(nom.block("F", nm)[:, :dim], axis=1)))
            for nm in system.contacts}


def min_squeeze(system: System, nom: Nominal) -> float | None:
    """Least squeeze force (N) of the followers over the grid; None without a follower."""
    dim = system.space.position_dim
    p_o = _positions(nom, system.object, dim)
    worst = None
    for nm in system.followers:
        d = p_o - _positions(nom, nm, dim)
        u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        s = float(np.min(np.sum(nom.block("F", nm)[:, :dim] * u, axis=1)))
        worst = s if worst is None else min(worst, s)
    return worst


@caches.memoize("sweep.transports", 8)
def _transport(space) -> ca.Function:
    """The space's rigid transfer (237) as a CasADi Function, to map over the grid."""
    Y, Pf, Pt = (ca.SX.sym(nm, space.n) for nm in ("Y", "P_from", "P_to"))
    return ca.Function("transport", [Y, Pf, Pt], [space.transport(Y, Pf, Pt)])


def max_deviation(task: Task, nom: Nominal) -> float:
    """Largest node distance (m) from the rigid transport of its end-of-gripping position."""
    system = task.system
    space, dim = task.space, system.space.position_dim
    P, Ps, _ = task.reference_on(nom.t)
    ph_of = task.phase_of(nom.t)
    worst, t_ref = 0.0, system.t_start
    for ph in task.phases:
        if ph.kind == "gripping":
            t_ref = ph.t1
        rows = np.flatnonzero(ph_of == ph.index)
        if not ph.moving or rows.size == 0:
            continue
        move = mapped(_transport(space), rows.size)
        for node in task.model.names:
            Y0 = np.array([nom.sample(f"Y.{node}.{c}", [t_ref])[0] for c in system.coords])
            ref = np.asarray(move(np.tile(Y0[:, None], rows.size), Ps[rows].T, P[rows].T)).T
            dev = np.linalg.norm(nom.block("Y", node)[rows, :dim] - ref[:, :dim], axis=1)
            worst = max(worst, float(dev.max()))
    return worst


def figures_of_merit(task: Task, nom: Nominal) -> dict[str, float | None]:
    """Every figure of merit of ``nom``, a nominal of ``task`` (see the module's description), by
    column name."""
    system = task.system
    out = {**_torques(system, nom), **_forces(system, nom, system.space.position_dim)}
    out["min_squeeze"] = min_squeeze(system, nom)
    out["max_deviation"] = max_deviation(task, nom)
    return out
