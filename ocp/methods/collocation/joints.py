"""Joint space of the collocation: the arms' joints as NLP unknowns.

With ``collocation.joint_space: true`` every contact that has an ``arm:`` adds its joint
positions q to the polynomials of the transcription.  In feasibility mode q is algebraic (like a
massless node: q̇ and q̈ are the polynomial's time derivatives): q follows the closure of node
motions the spec fixes, so the derivatives differ from the IK's rates by the interpolation error
only, and a velocity jump the spec prescribes at a phase boundary stays a jump.  In optimal mode
the joint velocities q̇ are polynomials too, a second-order state like a node's (Y, V):
``dq/dt = q̇`` at the collocation points (:meth:`JointSpace.rate_labels`), q̇ = 0 at the start (at
rest, as the nodes), q̈ in the torques the rate of the q̇ polynomial.  q̇ is then continuous at mesh
points and q̈ its derivative, so the torques are those of a motion the arm makes; with q
algebraic, the free forces' polynomials (continuous, their rates not) let the nodes' and joints'
velocities jump at mesh points, and the optimizer put the velocity changes into those jumps, where
no torque row sees them (the per-sample QP of :mod:`ocp.distribution` found a q̈ that was not the
rate of q̇, and forces that broke a torque limit on the motion they give: benchmarks/RESULTS.md,
"Measurements behind the code's choices").
q is tied to the contact node by the closure (258)

    e(q, Y_c) = 0,   e = (p(q) − p_c,  2 tan(φ/2) u)   in the space's rows,

with ``φ u`` the rotation of ``E = R(q) R_cᵀ`` (world axes; ``2 vee(E − Eᵀ) / (1 + tr E)``: smooth,
zero only at the target, derivative the angular Jacobian there).  Rows: line z; planar x, z and
the rotation about y (plus the rotations about x and z for an arm that can leave the plane);
spatial all six.  The torques (259) ``τ = RNEA(q, q̇, q̈) + Jᵀ F_c`` are the :class:`~ocp.arms.Arm`'s
symbolic ``torque`` Function, so the limits (URDF, overridden by the spec's ``limits:``) are
path inequalities and the ``effort`` objective is ``∫ |τ|²``.  In optimal mode, where q and q̇ are
both unknowns, their position and velocity limits are bounds of those unknowns (at the mesh and
collocation points, the points the rows were checked at without extra output samples): IPOPT keeps
its iterates inside them and needs no Jacobian or Hessian row for them; only the torques are rows.

A limit of 0 or infinity is read as "not given" (URDF's default for a missing attribute).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.arms import (
    Arm,
    inverse_kinematics,
    joint_columns,
    joint_torques_transpose,
    limit_violation,
    limited_inverse_kinematics,
    wrench_from_coords,
)
from ocp.errors import ModelError
from ocp.core.space import FRAME_ROWS, Space


def _given(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return np.isfinite(x) & (x > 0)


@dataclass(frozen=True, eq=False)
class ArmSlot:
    """One arm in the joint block: its rows and the limits that enter the NLP."""

    contact: str
    arm: Arm
    offset: int  # first index of its q in the joint block
    rows: tuple[int, ...]  # rows of pose_error in the closure

    @property
    def nq(self) -> int:
        return self.arm.nq

    @property
    def redundant(self) -> bool:
        """More joints than closure rows: the posture term (:mod:`.objectives`) resolves it."""
        return self.arm.nq > len(self.rows)


class JointSpace:
    """The arms of a system inside the collocation (see the module docstring).

    The arms are the system's (:attr:`~ocp.model.system.System.arms`, loaded once with its
    gravity), in the contacts' order.
    """

    def __init__(self, system, opts):
        self.space = system.space
        self.limits = opts.limits
        slots, offset = [], 0
        for i, name in enumerate(system.contacts):
            arm = system.arms.get(name)
            if arm is None:
                continue
            rows = self.space.task_rows
            if self.space.fixed_rows and not self._stays_in_space(arm, self.space):
                rows = self.space.constrained_rows
            if arm.nq < len(rows):
                raise ModelError(f"contacts[{i}].arm: arm {name!r} has {arm.nq} joints, but its closure (258) in "
                                 f"{self.space.name!r} has {len(rows)} rows: it cannot follow the contact")
            slots.append(ArmSlot(name, arm, offset, rows))
            offset += arm.nq
        if not slots:
            raise ModelError("collocation.joint_space: no contact has an 'arm:'")
        self.slots = tuple(slots)
        self.n_q = offset

    @staticmethod
    def _stays_in_space(arm: Arm, space: Space) -> bool:
        """Whether the arm's node frame never moves along the 6-D rows outside the space's task
        rows (planar: y, and the rotations about x and z), at random configurations."""
        off = [r for r in range(6) if r not in space.task_rows]
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, arm.nq)
            J = np.asarray(arm.jacobian(q))
            if np.max(np.abs(J[off])) > 1e-12:
                return False
        return True

    # ------------------------------------------------------------------ labels
    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(f"q.{s.contact}.{j}" for s in self.slots for j in s.arm.joint_names)

    def closure_labels(self, family: str = "closure"):
        return [(family, f"arm={s.contact}, coord={FRAME_ROWS[r]}") for s in self.slots for r in s.rows]

    def rate_labels(self, family: str = "joint_kinematics"):
        """One row per joint: ``dq/dt − q̇`` (or, at the start, ``q̇``)."""
        return [(family, f"arm={s.contact}, joint={j}") for s in self.slots for j in s.arm.joint_names]

    # ------------------------------------------------------------------ expressions
    def q_of(self, slot: ArmSlot, q):
        return q[slot.offset:slot.offset + slot.nq]

    def closure(self, Y_of, q):
        """Closure rows of every arm; ``Y_of(contact)`` gives the node's coordinates."""
        out = []
        for s in self.slots:
            p, R = s.arm.fk(self.q_of(s, q))
            e = self.space.pose_error(p, R, Y_of(s.contact))
            out += [e[r] for r in s.rows]
        return ca.vertcat(*out)

    def torques(self, q, dq, ddq, F_of):
        """Stacked τ (259) of every arm; ``F_of(contact)`` gives its contact force (space coordinates)."""
        return ca.vertcat(*[s.arm.torque(self.q_of(s, q), self.q_of(s, dq), self.q_of(s, ddq),
                                         self.space.embed6(F_of(s.contact))) for s in self.slots])

    def _limit(self, slot: ArmSlot, j: int, kind: str) -> tuple[float, float] | None:
        """(lower, upper) of joint ``j``'s ``kind`` limit (position, velocity, torque), None when the
        options leave it out or the arm does not give it."""
        if not getattr(self.limits, kind):
            return None
        a = slot.arm
        if kind == "position":
            lo, hi = a.position_lower[j], a.position_upper[j]
            return (float(lo), float(hi)) if np.isfinite(lo) or np.isfinite(hi) else None
        lim = a.velocity_limit[j] if kind == "velocity" else a.effort_limit[j]
        return (-float(lim), float(lim)) if _given(lim) else None

    def bounds(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) per joint of the block (n_q,) of the ``kind`` limit (position or velocity),
        ±inf where none is given: the bounds of the q or q̇ unknowns in optimal mode."""
        lo, hi = np.full(self.n_q, -np.inf), np.full(self.n_q, np.inf)
        for s in self.slots:
            for j in range(s.nq):
                lim = self._limit(s, j, kind)
                if lim is not None:
                    lo[s.offset + j], hi[s.offset + j] = lim
        return lo, hi

    def inequalities(self, q, dq, tau, kinds=("position", "velocity", "torque")):
        """(rows, labels, lower, upper) of the active limits of ``kinds`` (optimal mode: torque only,
        the position and velocity limits being bounds of the unknowns, :meth:`bounds`)."""
        rows, lab, lo, hi = [], [], [], []
        values = {"position": q, "velocity": dq, "torque": tau}
        for kind in kinds:
            for s in self.slots:
                for j, joint in enumerate(s.arm.joint_names):
                    lim = self._limit(s, j, kind)
                    if lim is None:
                        continue
                    rows.append(values[kind][s.offset + j])
                    lab.append((f"{kind}_limit", f"arm={s.contact}, joint={joint}"))
                    lo.append(lim[0])
                    hi.append(lim[1])
        return rows, lab, lo, hi

    # ------------------------------------------------------------------ numeric
    def guess(self, Y_nodes: dict) -> np.ndarray:
        """q (n_q, M) from node trajectories ``{contact: (M, n)}`` by the arms' IK (q_reference if it fails).

        The plain IK (Newton) first: a guess needs no barrier margin, only to start inside the
        bounds the solver starts from, so its result is kept when it is inside the position
        limits (after the whole-turn shift of :meth:`_into_limits`).  Where it leaves a limit or
        fails (a redundant arm whose posture-nearest branch is out of reach) and the limits enter
        the NLP, :func:`~ocp.arms.limited_inverse_kinematics` (the QP IK) solves it again; the
        samples are spaced 1 s apart for it.  (The QP IK costs many times the plain one per
        sample, and routing every arm near a limit through it slowed the joint-space build of
        three UR5s by a large factor: benchmarks/RESULTS.md, "Measurements behind the code's
        choices".)
        """
        out = []
        for s in self.slots:
            Y = Y_nodes[s.contact]
            args = (s.arm, self.space, np.arange(Y.shape[0], dtype=float), Y, np.zeros_like(Y), np.zeros_like(Y))
            out.append(self._ik_guess(s.arm, args).T)
        return np.vstack(out)

    def _ik_guess(self, arm: Arm, args) -> np.ndarray:
        try:
            q = self._into_limits(arm, inverse_kinematics(*args, tol=1e-6).q)
            if not self.limits.position or limit_violation(arm, q, np.zeros_like(q)) <= 1e-12:
                return q
        except ModelError:
            if not self.limits.position:
                return np.tile(arm.q_reference, (args[3].shape[0], 1))
        try:
            return self._into_limits(arm, limited_inverse_kinematics(*args, tol=1e-6)[0].q)
        except ModelError:
            return np.tile(arm.q_reference, (args[3].shape[0], 1))

    def _into_limits(self, arm: Arm, q: np.ndarray) -> np.ndarray:
        """Revolute joints shifted by whole turns (one per joint, the same at every sample, so FK and
        smoothness are unchanged) to violate the position limits the least, if they enter the NLP."""
        if not self.limits.position:
            return q
        q = q.copy()
        for j in range(arm.nq):
            lo, hi = arm.position_lower[j], arm.position_upper[j]
            if arm.prismatic[j] or not (np.isfinite(lo) or np.isfinite(hi)):
                continue

            def violation(k, j=j, lo=lo, hi=hi):
                v = q[:, j] + 2 * np.pi * k
                return float(np.sum(np.maximum(lo - v, 0) + np.maximum(v - hi, 0))), abs(k)

            best = min(range(-3, 4), key=violation)
            q[:, j] += 2 * np.pi * best
        return q

    def columns(self, q, dq, ddq, F_of) -> tuple[dict, dict, dict]:
        """Nominal columns (as :func:`ocp.arms.joint_columns`) from sampled joint polynomials (M, n_q)
        and contact forces ``F_of(contact) -> (M, n)``; residuals recomputed independently:
        ``closure.<arm>`` (pose error, m or rad, numeric FK) and ``torque_check.<arm>`` (RNEA + Jᵀ F)."""
        cols, units, res = {}, {}, {}
        for s in self.slots:
            sl = slice(s.offset, s.offset + s.nq)
            W = wrench_from_coords(self.space, F_of(s.contact))
            tau = np.asarray(s.arm.torque.map(q.shape[0])(q[:, sl].T, dq[:, sl].T, ddq[:, sl].T, W.T)).T
            c, u = joint_columns(s.arm, q[:, sl], dq[:, sl], ddq[:, sl], tau)
            cols.update(c)
            units.update(u)
            res[f"torque_check.{s.contact}"] = float(np.abs(tau - joint_torques_transpose(
                s.arm, q[:, sl], dq[:, sl], ddq[:, sl], W)).max())
        return cols, units, res

    def closure_residual(self, q: np.ndarray, Y_of) -> dict:
        """Largest pose error per arm (m or rad) by numeric FK, all six rows checked where the space fixes them."""
        out = {}
        for s in self.slots:
            sl = slice(s.offset, s.offset + s.nq)
            M = q.shape[0]
            p, R = s.arm.fk.map(M)(q[:, sl].T)
            p = np.asarray(p).T
            R = np.asarray(R).reshape(3, M, 3).transpose(1, 0, 2)
            Y = Y_of(s.contact)
            err = np.zeros(M)
            for k in range(M):
                dp, angle = self.space.pose_distance(p[k], R[k], Y[k])
                err[k] = max(np.abs(dp).max(), angle)
            out[f"closure.{s.contact}"] = float(err.max())
        return out

