"""The phase task: the problem both methods solve, declared once from the system.

For every phase the task holds the prescribed node (the object, or the leader) and its pose
signal, the follower-force source (prescribed in its frame, coordinated Stage 1, or free), and
the reference of the fictitious unloaded state (the prescribed pose at the end of gripping,
carried rigidly in motion phases, (237)).  Once for the whole problem it classifies the unknown
coordinates by their differential order and assembles Newton's law of the nodes through the
model's one ``residual`` Function; per phase, :attr:`Task.rows_of` says which rows are equations
where contacts are positioned or the object rests on its support (:mod:`ocp.model.pins`).

The book (:mod:`ocp.methods.book`) integrates this task; the collocation (:mod:`ocp.methods.collocation`) lays
it out as an NLP; :mod:`ocp.pipeline` and :mod:`ocp.results.columns` check a nominal against it.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal, Sequence

import casadi as ca
import numpy as np

from ocp.errors import ModelError
from ocp.core import caches
from ocp.core.maps import evaluate
from ocp.core.profiles import Signal
from ocp.model.stage1 import jet_of, stage1_function
from ocp.model.pins import PhaseRows, phase_rows
from ocp.model.system import System

# phase index -> follower -> FollowerForce (a signal and its frame): load distribution's choice
ForceSchedule = dict

Source = Literal["prescribed", "coordinated", "free"]


@dataclass(frozen=True)
class TaskPhase:
    """One phase of the task.

    Attributes
    ----------
    pose : Signal
        Prescribed pose of the object or the leader (m, rad).
    forces : dict follower -> FollowerForce, or None
        The follower forces' signals (None when the spec says ``coordinated``).
    source : {"prescribed", "coordinated", "free"}
        Where the follower forces come from in this phase.
    reference : (n,) array
        Pose of the prescribed node at the end of the latest gripping phase (the start of the
        moving unloaded state; the start pose before any gripping).
    moving : bool
        True in motion phases: the unloaded state moves with the prescribed node.
    reference_theta : casadi.SX or None
        ``reference`` as an expression of the model's parameters (when the model has them).
    """

    index: int
    name: str
    kind: str
    t0: float
    t1: float
    pose: Signal
    forces: dict | None
    source: Source
    reference: np.ndarray
    moving: bool
    reference_theta: ca.SX | None = None  # ``reference`` in the model's parameters (theta.symbol)


class Task:
    """The nominal-synthesis task of a system: all a method sees.

    Parameters
    ----------
    system : System
        Built once from a spec (:func:`ocp.pipeline.system_of`).
    free : sequence of bool, optional
        Per phase: the follower forces are unknowns of the method (the collocation's optimal
        mode).  Default: none is free.
    forces : ForceSchedule, optional
        The follower forces of the ``distributed`` phases, as load distribution chose them
        (:mod:`ocp.distribution`); such a phase without a schedule reads as ``coordinated``,
        the motion load distribution starts from.

    Notes
    -----
    When ``system.theta`` is set (the system built with parameters) the phase signals are
    parametric too, and ``balance``, ``prescribed_forces`` and ``coordinated_forces`` take a
    ``theta`` keyword (a symbol or value of ``theta``'s shape) that writes them in the
    parameters; without it they are the spec's numbers, as without parameters.
    """

    def __init__(self, system: System, free: Sequence[bool] | None = None, *, forces: ForceSchedule | None = None):
        self.system, self.model, self.space, self.n = system, system.model, system.space, system.n
        self.theta = system.theta
        self.schedule = forces
        free = [False] * len(system.phases) if free is None else list(free)
        first = system.phases[0]
        ref = first.pose.evaluate([first.t0])[0]
        ref_theta = None if self.theta is None else first.pose.parametric(first.t0, 0)
        phases = []
        for ph in system.phases:
            i = ph.index
            if ph.kind == "gripping":
                ref = ph.pose.evaluate([ph.t1])[0]
                ref_theta = None if self.theta is None else ph.pose.parametric(ph.t1, 0)
            f = ph.signals if ph.forces == "prescribed" else (forces.get(i) if forces is not None else None)
            # 'coordinated' only after a gripping phase (checked at load)
            source = "free" if free[i] else ("prescribed" if f is not None else "coordinated")
            phases.append(TaskPhase(i, ph.name, ph.kind, ph.t0, ph.t1, ph.pose, f, source, ref.copy(),
                                    ph.kind == "motion", ref_theta))
        self.phases: tuple[TaskPhase, ...] = tuple(phases)
        for ph in system.phases:
            if free[ph.index] and (ph.positions or ph.supported):
                raise ModelError(f"phase {ph.name!r}: positions or a support in a phase whose follower forces are "
                                 "free (the collocation's optimal mode) are not supported")
        self.rows_of: tuple[PhaseRows, ...] = tuple(phase_rows(self, ph) for ph in system.phases)

    def with_forces(self, forces: ForceSchedule) -> Task:
        """This task with the distributed phases' follower forces taken from ``forces``."""
        free = [ph.source == "free" for ph in self.phases]
        return Task(self.system, free, forces=forces)

    # ------------------------------------------------------------------ parameters
    def _theta(self, theta):
        """The parameters' symbol or value to write in, checked against the model's ``theta``."""
        if self.theta is None:
            raise ValueError("expected a model built with parameters (ocp.pipeline.system_of(spec, theta)) for a theta keyword")
        return theta

    @cached_property
    def _reference_fns(self) -> tuple[ca.Function, ...]:
        th = self.theta.symbol
        return tuple(ca.Function(f"reference_{ph.index}", [th], [ca.SX(ph.reference_theta)], ["theta"], ["Ps"])
                     for ph in self.phases)

    @cached_property
    def _gravity_fn(self) -> ca.Function:
        th = self.theta.symbol
        return ca.Function("G_theta", [th], [self.model.parametric_G], ["theta"], ["G"])

    # ------------------------------------------------------------------ nodes
    @cached_property
    def prescribed(self) -> str:
        """The node whose pose is given: the object (object conditions) or the leader."""
        return self.system.object if self.system.conditions == "object" else self.system.leader

    @cached_property
    def unknown(self) -> tuple[str, ...]:
        """The nodes whose poses the methods find (internal order)."""
        return tuple(nm for nm in self.model.names if nm != self.prescribed)

    @cached_property
    def eq_nodes(self) -> tuple[str, ...]:
        """Nodes whose Newton law is an equation: all but the leader, whose row gives its force."""
        return tuple(nm for nm in self.model.names if nm != self.system.leader)

    def rows(self, names) -> np.ndarray:
        """Indices of the nodes ``names`` in the stacked node vector."""
        return np.concatenate([np.arange(self.model.slice(nm).start, self.model.slice(nm).stop) for nm in names])

    @cached_property
    def y_index(self) -> np.ndarray:
        """Stacked indices of the unknown coordinates."""
        return self.rows(self.unknown)

    @cached_property
    def eq_rows(self) -> np.ndarray:
        """Stacked indices of the equation rows (Newton's law of ``eq_nodes``)."""
        return self.rows(self.eq_nodes)

    @cached_property
    def order(self) -> np.ndarray:
        """Differential order of every unknown coordinate (``y_index`` order).

        2 when its own row is an equation with inertia (its acceleration enters), 1 when the
        nominal's damping couples its velocity into an equation row, 0 (algebraic) otherwise.
        """
        m, n = self.model, self.model.n
        Y, dnu = ca.SX.sym("Y", m.size), ca.SX.sym("dnu", m.size)
        W = np.asarray(ca.Function("W", [Y], [ca.jacobian(m.inertial(Y, ca.DM.zeros(m.size), dnu), dnu)])(m.Yu))
        D = m.D if self.system.damping else np.zeros_like(m.D)
        out = []
        for gi in self.y_index:
            node = m.names[gi // n]
            if node in self.eq_nodes and W[gi, gi] > 0:
                out.append(2)
            elif np.any(np.abs(D[self.eq_rows, gi]) > 0):
                out.append(1)
            else:
                out.append(0)
        return np.asarray(out)

    def node_order(self) -> dict[str, int]:
        """Unknown node -> order, for methods that integrate node by node.

        Raises
        ------
        ModelError
            When a node's coordinates have different orders.
        """
        out, n = {}, self.n
        for j, nm in enumerate(self.unknown):
            orders = set(self.order[j * n:(j + 1) * n].tolist())
            if len(orders) != 1:
                raise ModelError(f"node {nm!r}: its coordinates have different differential orders {sorted(orders)} "
                                 "(mass without inertia, or damping on some coordinates only)")
            out[nm] = orders.pop()
        return out

    # ------------------------------------------------------------------ time
    def phase_of(self, t) -> np.ndarray:
        """Phase index of each time (s); a boundary belongs to the phase that ends there."""
        ends = np.array([ph.t1 for ph in self.phases])
        tol = 1e-9 * max(1.0, abs(self.system.t_end))
        return np.minimum(np.searchsorted(ends, np.asarray(t, float) - tol, side="left"), len(ends) - 1)

    # ------------------------------------------------------------------ reference
    def reference(self, i: int, t):
        """Symbolic (P, Ps, dP) of phase ``i`` at time ``t``: the rigid reference of the unloaded state."""
        ph = self.phases[i]
        return self.reference_at(i, ph.pose.symbolic(t, 0), ph.pose.symbolic(t, 1), ca.DM(ph.reference))

    def reference_at(self, i: int, P, dP, Ps):
        """(P, Ps, dP) of phase ``i`` from the prescribed pose ``P``, its rate ``dP`` and the
        end-of-gripping pose ``Ps`` (numbers or symbols): carried in motion phases, at rest else."""
        if self.phases[i].moving:
            return P, Ps, dP
        return Ps, Ps, 0 * dP

    def reference_parametric(self, i: int, t, theta=None):
        """(P, Ps, dP) of phase ``i`` at time ``t`` in the parameters (default ``theta.symbol``).

        ``Ps`` is the prescribed pose at the end of the latest gripping phase, which depends on
        that phase's profile numbers (and on the start pose, through held coordinates).
        """
        ph = self.phases[i]
        theta = self.theta.symbol if self._theta(theta) is None else theta
        Ps = self._reference_fns[i](theta)
        if ph.moving:
            return ph.pose.parametric(t, 0, theta), Ps, ph.pose.parametric(t, 1, theta)
        return Ps, Ps, ca.DM.zeros(self.n)

    def reference_on(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numeric (P, Ps, dP) at times ``t`` (s), each (len(t), n)."""
        t = np.atleast_1d(np.asarray(t, float))
        P, Ps, dP = (np.zeros((t.size, self.n)) for _ in range(3))
        ph_of = self.phase_of(t)
        for ph in self.phases:
            mask = ph_of == ph.index
            if not np.any(mask):
                continue
            Ps[mask] = ph.reference
            if ph.moving:
                P[mask], dP[mask] = ph.pose.evaluate(t[mask], 0), ph.pose.evaluate(t[mask], 1)
            else:
                P[mask] = ph.reference
        return P, Ps, dP

    # ------------------------------------------------------------------ follower forces
    def prescribed_forces(self, i: int, t, R0, theta=None):
        """Stacked world wrenches of the followers from their signals (symbolic).

        Object-frame forces rotate with the object (rotation ``R0``); a follower without a
        signal exerts none.  With ``theta``: in the parameters.
        """
        f = self.phases[i].forces or {}
        if theta is None:
            values = {nm: f[nm].signal.symbolic(t, 0) for nm in f}
        else:
            values = {nm: f[nm].signal.parametric(t, 0, self._theta(theta)) for nm in f}
        return self.prescribed_forces_from(i, values, R0)

    def prescribed_forces_from(self, i: int, signals: dict, R0):
        """Stacked world wrenches of the followers from their signals' values ``signals``
        (follower -> wrench in the signal's frame; numbers or symbols)."""
        f = self.phases[i].forces or {}
        parts = []
        for nm in self.system.followers:
            if nm not in f:
                parts.append(ca.SX.zeros(self.n))
                continue
            w = signals[nm]
            parts.append(self.space.rotate_wrench(R0, w) if f[nm].frame == "object" else w)
        return ca.vertcat(*parts)

    @cached_property
    def _rotate_wrench(self) -> ca.Function:
        """``(R, w) -> world wrench``: :meth:`Space.rotate_wrench` as one Function (numeric samples, mapped)."""
        pos = self.space.position_dim
        R, w = ca.SX.sym("R", pos, pos), ca.SX.sym("w", self.n)
        return ca.Function("rotate_wrench", [R, w], [self.space.rotate_wrench(R, w)])

    def prescribed_forces_on(self, i: int, t: np.ndarray, R0: np.ndarray) -> np.ndarray:
        """Numeric stacked world wrenches (len(t), n·followers); ``R0`` (pos, pos·len(t)) per sample."""
        f = self.phases[i].forces or {}
        out = []
        for nm in self.system.followers:
            if nm not in f:
                out.append(np.zeros((len(t), self.n)))
                continue
            w = f[nm].signal.evaluate(t)
            if f[nm].frame == "object":  # all samples in one call (R0 holds them side by side)
                w = evaluate(self._rotate_wrench, len(t), np.asarray(R0, float), w.T)[0].T
            out.append(w)
        return np.hstack(out)

    def coordinated_forces(self, i: int, t, Y_end, F_end, theta=None):
        """Stage-1 forces of the followers in phase ``i`` (5.4.3 / 5.4.4 Steps 4–9), stacked world wrenches.

        ``Y_end``: the stacked end-of-gripping poses of every node (internal order); ``F_end``:
        the followers' stacked end-of-gripping contact wrenches.  The variant follows the pole:
        the object with object conditions, the leader's contact with leader conditions
        (:mod:`ocp.model.stage1`).  With ``theta``: in the parameters (``Y_end``, ``F_end`` then
        given in them too).
        """
        ph = self.phases[i]
        if theta is None:
            return self.coordinated_forces_at(i, Y_end, F_end, jet_of(ph.pose, t), ca.DM(ph.reference))
        theta = self._theta(theta)
        return self.coordinated_forces_at(i, Y_end, F_end, jet_of(ph.pose, t, theta), self._reference_fns[i](theta), theta)

    def coordinated_forces_at(self, i: int, Y_end, F_end, jet, Ps, theta=None):
        """:meth:`coordinated_forces` from the pole's jet ``jet`` (its pose and first four rates,
        stacked; numbers or symbols) and its end-of-gripping pose ``Ps``."""
        n, nf = self.n, len(self.system.followers)
        return self.stage1(i, Y_end, F_end, jet, Ps, theta)["Fc"][n:n + n * nf]

    def stage1_function(self, i: int, parametric: bool = False) -> ca.Function:
        """Phase ``i``'s Stage-1 Function (:func:`ocp.model.stage1.stage1_function`), made once."""
        return caches.kept_on(self, "stage1", (i, parametric), lambda: stage1_function(self, i, parametric))

    def stage1(self, i: int, Y_end, F_end, jet, Ps, theta=None) -> dict:
        """The quasi-static motion of Stage 1 in phase ``i``: every node's ``Y``, ``dY``, ``ddY``,
        the contacts' wrenches ``Fc`` (leader first) and the elastic wrenches ``Fe``
        (:func:`ocp.model.stage1.stage1_function`)."""
        parametric = theta is not None
        f = self.stage1_function(i, parametric)
        args = [Y_end, F_end, jet, Ps] + ([self._theta(theta)] if parametric else [])
        return dict(zip(f.name_out(), f(*args)))

    # ------------------------------------------------------------------ positions (ocp.model.pins)
    def targets(self, i: int, t, k: int = 0, theta=None):
        """Stacked pin targets of phase ``i`` (their ``k``-th time derivative) at time ``t`` (symbolic);
        with ``theta``: in the parameters."""
        pos = self.system.phases[i].positions
        if theta is None:
            values = {nm: p.signal.symbolic(t, k) for nm, p in pos.items()}
        else:
            values = {nm: p.signal.parametric(t, k, self._theta(theta)) for nm, p in pos.items()}
        return self.targets_from(i, values, k)

    def targets_from(self, i: int, values: dict, k: int = 0):
        """Stacked pin targets from the positioned contacts' values (contact -> n components)."""
        return self.rows_of[i].targets(self.model.slice, values, k, self.model.size)

    def contact_forces(self, i: int, R, Fs):
        """Stacked world wrenches of every contact (leader first) from the balance ``R`` (:meth:`balance`
        with ``Fs``): the leader's row, the followers' ``Fs`` with their pinned coordinates' rows."""
        return ca.vertcat(R[self.model.slice(self.system.leader)], self.rows_of[i].completed(R, Fs, self.n))

    def forced_on(self, phase: np.ndarray) -> np.ndarray:
        """(len(phase), n·followers) mask: per sample (its phase index), the followers' coordinates whose
        force is their Newton row."""
        out = np.zeros((len(phase), self.n * len(self.system.followers)), bool)
        for i, rows in enumerate(self.rows_of):
            out[np.ix_(np.asarray(phase) == i, np.asarray(rows.forced, int) - self.n)] = True
        return out

    # ------------------------------------------------------------------ Newton's law
    def balance(self, Y, dY, ddY, Fs, P, Ps, dP, theta=None):
        """Newton's law of every node with the leader's force left out (symbolic, stacked).

        ``Y``, ``dY``, ``ddY``: stacked poses and generalized rates; ``Fs``: the followers'
        world wrenches (N, N·m).  The leader's row is then its required contact force.  With
        ``theta``: the model's parametric residual at those parameters.
        """
        m, n = self.model, self.n
        nu, dnu = m.twist(Y, dY), m.twist_dot(Y, dY, ddY)
        Fc = ca.vertcat(ca.DM.zeros(n), Fs)
        if theta is not None:
            return m.parametric["residual"](Y, nu, dnu, Fc, P, Ps, dP, self._theta(theta))
        return m.residual(Y, nu, dnu, Fc, P, Ps, dP)

    def residual_on(self, Y, nu, dnu, Fc, P, Ps, dP) -> np.ndarray:
        """Numeric Newton residual of every node, arrays (N, ·) in, (N, size) out."""
        N = Y.shape[0]
        return evaluate(self.model.residual, N, Y.T, nu.T, dnu.T, Fc.T, P.T, Ps.T, dP.T)[0].T
