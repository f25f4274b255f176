"""The optimal mode's objective: a sum of named, weighted terms (crocoddyl's ``addCost`` shape).

Each term is an object with a ``name`` and a ``value(point)``: the integrand (without its
weight) at one collocation point, a CasADi expression in SI units; :class:`Objective` holds the
terms with their weights and sums them.  A term is registered once (:func:`register`, in the
order of the density's sum) under the name of its :data:`~ocp.spec.options.OBJECTIVE_TERMS`
declaration, which gives its unit and what it needs (the load-time checks read it there); a new
term is that declaration, its weight field in :class:`~ocp.spec.options.ObjectiveSpec`, and one
class here.  In feasibility mode the only term is :class:`Posture`, and only for redundant arms
in joint space (their redundancy rule).  In optimal mode with joint_space the regularization
:class:`JointAcceleration` is added to whatever the spec asks for.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ocp.errors import ModelError
from ocp.core.space import Space
from ocp.spec.options import OBJECTIVE_TERMS, ObjectiveTerm, TermNeeds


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
    """Stacked :meth:`~ocp.core.space.Space.deviation` of several nodes' poses from their targets."""
    n = space.n
    return ca.vertcat(*[space.deviation(Y[j * n:(j + 1) * n], target[j * n:(j + 1) * n])
                        for j in range(Y.shape[0] // n)])


class Term:
    """An objective term: ``name`` (its declaration in :data:`~ocp.spec.options.OBJECTIVE_TERMS`),
    ``value(point)`` (the integrand, without its weight) and ``build(dae)`` (the term of one
    problem, or None where it has nothing to act on)."""

    name: str = ""

    @classmethod
    def declaration(cls) -> ObjectiveTerm:
        return OBJECTIVE_TERMS[cls.name]

    @classmethod
    def units(cls) -> str:
        """The SI unit of the integrand (the weight's is its inverse, per second)."""
        return cls.declaration().units

    @classmethod
    def needs(cls) -> TermNeeds:
        """What the term needs of the spec (joint_space, a degree, a gripping phase)."""
        return cls.declaration().needs

    @classmethod
    def build(cls, dae):
        """The term for the problem ``dae`` (a :class:`~ocp.methods.collocation.problem.CollocationDAE`)."""
        return cls()

    def value(self, x: PathPoint):
        raise NotImplementedError


#: The term classes by name, in registration order: the order of the density's sum.
TERMS: dict[str, type[Term]] = {}


def register(cls: type[Term]) -> type[Term]:
    """Add a term class to :data:`TERMS` (a class decorator); its name must be declared in
    :data:`~ocp.spec.options.OBJECTIVE_TERMS` (where its weight, unit and needs are)."""
    if cls.name not in OBJECTIVE_TERMS:
        raise ModelError(f"objective term {cls.name!r}: not declared in ocp.spec.options.OBJECTIVE_TERMS "
                         f"(declared: {', '.join(OBJECTIVE_TERMS)})")
    if cls.name in TERMS and TERMS[cls.name] is not cls:
        raise ModelError(f"objective term {cls.name!r} registered twice")
    TERMS[cls.name] = cls
    return cls


@register
class Coordination(Term):
    """Squared deviation (m², rad²) of the unknown nodes from the end-of-gripping state carried
    rigidly with the prescribed node (237): the followers keep their grip."""

    name = "coordination"

    def __init__(self, layout, grip_state: tuple[np.ndarray, np.ndarray]):
        self.L, (self.Yp_grip, self.Y_grip) = layout, grip_state

    @classmethod
    def build(cls, dae):
        return cls(dae.L, dae.grip_state)

    def target(self, Yp):
        """The unknown nodes' grip poses moved with the prescribed pose ``Yp``."""
        L, n = self.L, self.L.model.n
        Yps = ca.DM(self.Yp_grip)
        return ca.vertcat(*[L.task.space.transport(ca.DM(self.Y_grip[j * n:(j + 1) * n]), Yps, Yp)
                            for j in range(len(L.unknown))])

    def value(self, x: PathPoint):
        L = self.L
        target = self.target(x.Y[L.model.slice(L.prescribed)])
        return ca.sumsqr(pose_deviation(L.task.space, x.p[L.sY], target))


@register
class Jerk(Term):
    """Squared third time derivative of the contact nodes' coordinates ((m/s³)², (rad/s³)²)."""

    name = "jerk"

    def __init__(self, layout):
        self.L = layout

    @classmethod
    def build(cls, dae):
        return cls(dae.L)

    def value(self, x: PathPoint):
        L = self.L
        contact = [k for k in range(L.n_u) if L.coord_label(L.y_index[k])[0] != L.system.object]
        o2 = list(np.flatnonzero(L.order == 2))
        return ca.sumsqr(ca.vertcat(*[x.ddp[L.sV][o2.index(k)] if L.order[k] == 2 else x.dddp[k] for k in contact]))


@register
class ForceRate(Term):
    """Squared rate of the free follower forces ((N/s)², (N·m/s)²)."""

    name = "force_rate"

    def __init__(self, layout):
        self.L = layout

    @classmethod
    def build(cls, dae):
        return cls(dae.L) if dae.L.n_f else None  # no free forces: nothing to act on

    def value(self, x: PathPoint):
        return ca.sumsqr(x.dp[self.L.sF])


@register
class InternalForce(Term):
    """Squared difference (N², (N·m)²) of the follower wrenches in the object frame from their
    values at the end of gripping: the squeeze is kept."""

    name = "internal_force"

    def __init__(self, space: Space, followers: int, target: np.ndarray):
        self.space, self.followers, self.target_w = space, followers, np.asarray(target, float)

    @classmethod
    def build(cls, dae):
        return cls(dae.system.space, len(dae.system.followers), dae.grip_forces_object_frame)

    def value(self, x: PathPoint):
        n = self.space.n
        w = ca.vertcat(*[self.space.wrench_in_frame(x.R0, x.Fs[j * n:(j + 1) * n]) for j in range(self.followers)])
        return ca.sumsqr(w - ca.DM(self.target_w))


@register
class Effort(Term):
    """Squared joint torques ((N·m)², N²) of every arm (``joint_space: true``)."""

    name = "effort"

    def value(self, x: PathPoint):
        return ca.sumsqr(x.tau)


@register
class Posture(Term):
    """Squared distance (rad², m²) of the redundant arms' joints from their posture ``q_ref``
    (``q_guess``, else the middle of the limits): the redundancy rule of :mod:`ocp.arms`' IK
    (the configuration nearest to ``q_ref`` on the task manifold), as an integral."""

    name = "posture"

    def __init__(self, joints):
        self.slots = [s for s in joints.slots if s.redundant]
        self.joints = joints

    @classmethod
    def build(cls, dae):
        return cls(dae.L.joints)

    def value(self, x: PathPoint):
        return ca.sumsqr(ca.vertcat(*[self.joints.q_of(s, x.q) - ca.DM(s.arm.q_reference) for s in self.slots]))


#: The default weight ((rad/s²)⁻² per s, in the objective's units) of :class:`JointAcceleration` in optimal
#: mode with joint_space.  Measured on the line example held by planar 3R arms (two redundant joints
#: each), internal_force 1 and posture 1e-3, 50 intervals: without it the largest |q̈| was 211 rad/s²
#: and the end rates 2.7 rad/s; with 1e-6, 44 rad/s²; with 1e-4 (and 1e-3), 10 rad/s² and 0.24 rad/s,
#: the objective 2.4e-6 relative above the unregularized one (benchmarks/optimal_mode.py).
REGULARIZATION = 1e-4


class JointAcceleration(Term):
    """Squared joint accelerations ((rad/s²)², (m/s²)²) of every arm: the regularization the optimal
    mode with joint_space adds to any objective (``collocation.regularization``, default
    :data:`REGULARIZATION`).  The posture term keeps the redundant joints near q_ref, but under its
    small weight the cost is nearly flat along their self-motion, so round-off chose between motions
    with the same objective; with ∫ |q̈|² the optimum is unique and q̈ smooth.  Not a term of the
    spec's ``objective:`` (no weight there switches it off by accident)."""

    name = "regularization"

    def __init__(self, layout):
        self.L = layout

    def value(self, x: PathPoint):
        return ca.sumsqr(x.dp[self.L.sDQ])


def regularization_weight(opts) -> float:
    """The weight of :class:`JointAcceleration` the options give: 0 outside optimal mode with
    joint_space, else ``collocation.regularization`` or :data:`REGULARIZATION`."""
    if opts.mode != "optimal" or not opts.joint_space:
        return 0.0
    return REGULARIZATION if opts.regularization is None else float(opts.regularization)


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
    """The registered terms the options' ``objective`` switches on (weight ≠ 0), in
    :data:`TERMS`' order; in feasibility mode the posture term of redundant arms."""
    L, w, obj = dae.L, dae.opts.objective, Objective()
    for name, cls in TERMS.items():
        weight = getattr(w, name)
        term = cls.build(dae) if weight else None
        if term is not None:
            obj.add(name, term, weight)
    redundant = L.n_q and any(s.redundant for s in L.joints.slots)
    if "posture" not in obj.terms and redundant and dae.opts.mode == "feasibility":
        # The redundancy rule of feasibility mode: the posture term alone, weight 1 (rad²·s), makes the
        # underdetermined equations an equality-constrained least-squares NLP.
        obj.add("posture", Posture(L.joints), 1.0)
    reg = regularization_weight(dae.opts) if L.n_q and L.n_dq else 0.0
    if reg:
        obj.add(JointAcceleration.name, JointAcceleration(L), reg)
    return obj
