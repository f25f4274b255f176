"""The optimal mode's objective: a sum of named, weighted terms (crocoddyl's ``addCost`` shape).

Each term is an object with a ``name`` and a ``value(point)``: the integrand (without its
weight) at one collocation point, a CasADi expression in SI units; :class:`Objective` holds the
terms with their weights and sums them.  A new term is one class here and one line in
:func:`objective_for`.  In feasibility mode the only term is :class:`Posture`, and only for
redundant arms in joint space (their redundancy rule).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..space import Space


@dataclass(frozen=True)
class PathPoint:
    """What a term can read at one collocation point.

    ``p``, ``dp``, ``ddp``, ``dddp``: the polynomials and their time derivatives; ``Y``: the
    stacked node poses (prescribed node included); ``Fs``: the followers' world wrenches (N);
    ``R0``: the object's rotation; ``tau``, ``q``: the arms' torques and joint positions
    (``joint_space: true``) or None.
    """

    t: Any
    p: Any
    dp: Any
    ddp: Any
    dddp: Any
    Y: Any
    Fs: Any
    R0: Any
    tau: Any = None
    q: Any = None


def pose_deviation(space: Space, Y, target):
    """Stacked :meth:`~ocp.space.Space.deviation` of several nodes' poses from their targets."""
    n = space.n
    return ca.vertcat(*[space.deviation(Y[j * n:(j + 1) * n], target[j * n:(j + 1) * n])
                        for j in range(Y.shape[0] // n)])


class Coordination:
    """Squared deviation (m², rad²) of the unknown nodes from the end-of-gripping state carried
    rigidly with the prescribed node (237): the followers keep their grip."""

    name = "coordination"

    def __init__(self, layout, grip_state: tuple[np.ndarray, np.ndarray]):
        self.L, (self.Yp_grip, self.Y_grip) = layout, grip_state

    def target(self, Yp):
        """The unknown nodes' grip poses moved with the prescribed pose ``Yp``."""
        L, n = self.L, self.L.model.n
        Yps = ca.DM(self.Yp_grip)
        return ca.vertcat(*[L.model.space.transport(ca.DM(self.Y_grip[j * n:(j + 1) * n]), Yps, Yp)
                            for j in range(len(L.unknown))])

    def value(self, x: PathPoint):
        L = self.L
        target = self.target(x.Y[L.model.slice(L.prescribed)])
        return ca.sumsqr(pose_deviation(L.model.space, x.p[L.sY], target))


class Jerk:
    """Squared third time derivative of the contact nodes' coordinates ((m/s³)², (rad/s³)²)."""

    name = "jerk"

    def __init__(self, layout):
        self.L = layout

    def value(self, x: PathPoint):
        L = self.L
        contact = [k for k in range(L.n_u) if L.coord_label(L.y_index[k])[0] != L.spec.object.name]
        o2 = list(np.flatnonzero(L.order == 2))
        return ca.sumsqr(ca.vertcat(*[x.ddp[L.sV][o2.index(k)] if L.order[k] == 2 else x.dddp[k] for k in contact]))


class ForceRate:
    """Squared rate of the free follower forces ((N/s)², (N·m/s)²)."""

    name = "force_rate"

    def __init__(self, layout):
        self.L = layout

    def value(self, x: PathPoint):
        return ca.sumsqr(x.dp[self.L.sF])


class InternalForce:
    """Squared difference (N², (N·m)²) of the follower wrenches in the object frame from their
    values at the end of gripping: the squeeze is kept."""

    name = "internal_force"

    def __init__(self, space: Space, followers: int, target: np.ndarray):
        self.space, self.followers, self.target_w = space, followers, np.asarray(target, float)

    def value(self, x: PathPoint):
        n = self.space.n
        w = ca.vertcat(*[self.space.wrench_in_frame(x.R0, x.Fs[j * n:(j + 1) * n]) for j in range(self.followers)])
        return ca.sumsqr(w - ca.DM(self.target_w))


class Effort:
    """Squared joint torques ((N·m)², N²) of every arm (``joint_space: true``)."""

    name = "effort"

    def value(self, x: PathPoint):
        return ca.sumsqr(x.tau)


class Posture:
    """Squared distance (rad², m²) of the redundant arms' joints from their posture ``q_ref``
    (``q_guess``, else the middle of the limits): the redundancy rule of :mod:`ocp.arms`' IK
    (the configuration nearest to ``q_ref`` on the task manifold), as an integral."""

    name = "posture"

    def __init__(self, joints):
        self.slots = [s for s in joints.slots if s.redundant]
        self.joints = joints

    def value(self, x: PathPoint):
        return ca.sumsqr(ca.vertcat(*[self.joints.q_of(s, x.q) - ca.DM(s.arm.q_reference) for s in self.slots]))


@dataclass(frozen=True)
class WeightedTerm:
    name: str
    term: Any
    weight: float


class Objective:
    """Named terms with weights; the density is ``Σ weight · term.value(point)`` in the order added."""

    def __init__(self):
        self.terms: dict[str, WeightedTerm] = {}

    def add(self, name: str, term, weight: float) -> None:
        if name in self.terms:
            raise ValueError(f"objective term {name!r} added twice")
        self.terms[name] = WeightedTerm(name, term, float(weight))

    def density(self, x: PathPoint):
        cost = ca.SX(0)
        for wt in self.terms.values():
            cost += wt.weight * wt.term.value(x)
        return cost


def objective_for(dae) -> Objective:
    """The terms the spec's ``collocation.objective`` switches on (weight ≠ 0)."""
    L, w, obj = dae.L, dae.opts.objective, Objective()
    if w.coordination:
        obj.add("coordination", Coordination(L, dae.grip_state), w.coordination)
    if w.jerk:
        obj.add("jerk", Jerk(L), w.jerk)
    if w.force_rate and L.n_f:
        obj.add("force_rate", ForceRate(L), w.force_rate)
    if w.internal_force:
        obj.add("internal_force", InternalForce(L.model.space, len(L.spec.followers),
                                                dae.grip_forces_object_frame), w.internal_force)
    if w.effort:
        obj.add("effort", Effort(), w.effort)
    redundant = L.n_q and any(s.redundant for s in L.joints.slots)
    if w.posture:
        obj.add("posture", Posture(L.joints), w.posture)
    elif redundant and dae.opts.mode == "feasibility":
        # The redundancy rule of feasibility mode: the posture term alone, weight 1 (rad²·s), makes the
        # underdetermined equations an equality-constrained least-squares NLP.
        obj.add("posture", Posture(L.joints), 1.0)
    return obj
