"""Inverse kinematics (258) with joint limits and redundancy: one QP per step, by proxsuite.

:func:`inverse_kinematics_qp` has the signature and the result of
:func:`ocp.arms.inverse_kinematics` and can replace it.  It differs where that one is silent:
joint position and velocity limits are respected (or the sample is reported as blocked), and a
redundant arm (more joints than movable task rows, e.g. a 7-DOF Panda in ``spatial``) follows a
two-level hierarchy, the pose first and the posture below it.

Per sample the position is found by Newton (SQP) steps, each a QP in the step ``dq`` (rad or m)
for the posture problem::

    min  1/2 |q + dq - q_ref|^2                       (posture, the lower level)
    s.t. J_r(q) dq = -e_r(q, Y)                        (pose, the upper level: exact)
         max(lower, q_prev - v_max h) <= q + dq <= min(upper, q_prev + v_max h)

(J_r, e_r: the arm's node Jacobian and pose error on the task rows it can move; h the step to
the previous sample; the QP's Hessian also carries the symmetric part of d(J_r^T lam)/dq, lam
the previous step's pose multipliers), repeated until the pose error is below ``polish_tol``.  Its
fixed point is
the configuration nearest to ``q_ref`` on the task manifold within the limits; where no bound is
active that is :func:`ocp.arms.inverse_kinematics`'s own redundancy rule, and on a non-redundant
arm the posture has no say.  The first sample, and any sample that this Newton iteration cannot
close, is reached first by Levenberg-Marquardt steps with the same bounds (pose as a weighted
least-squares term, the posture 1e-6 below it).

The rates are the exact time derivatives of that q(t).  A velocity-level QP::

    min 1/2 dq^T H dq   s.t.   J_r dq = v_r,   |dq| <= v_max,   dq_j >= 0 (<= 0) on a lower
                                                                 (upper) position limit

(H the posture problem's Lagrangian Hessian, made convex off the task rows) decides which
joints stay on their limits; with those held, dq and ddq solve the position problem's KKT
conditions differentiated once and twice (``J_r ddq = a_r - dJ_r dq`` in the task rows), a
linear solve because the stationarity's Jacobian I + d(J_r^T lam)/dq is not symmetric.  Every
QP is a ``proxsuite.proxqp.dense.QP`` kept per problem and warm-started from the previous
sample's primal and dual solution (``WARM_START_WITH_PREVIOUS_RESULT``).

The per-sample loop runs by default in the compiled kernel (:mod:`ocp.arms.ik_kernel`), which
repeats this module's steps with the same functions and QPs; ``kernel=False`` runs it here, the
reference that the kernel is tested against.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from proxsuite import proxqp

from ocp.core import caches
from ocp.core.space import Space
from ocp.arms.barrier import BIG as _BIG, MARGIN, _Margin, within_margins  # noqa: F401 (MARGIN, within_margins: public here too)
from ocp.arms.ik import IKResult, ik_kit, _pose_residual, _task_rates, as_space, task_samples
from ocp.arms.ik_failures import check_pose_errors, position_failure, singular, too_fast
from ocp.arms.ik_kernel import kernel_inverse_kinematics
from ocp.arms.model import Arm

__all__ = ["MARGIN", "inverse_kinematics_qp", "within_margins"]


@dataclass(frozen=True, eq=False)
class _PoseRows:
    """CasADi functions of one arm's pose task in one space."""

    U: np.ndarray            # (k, s) basis of the task rows the arm can move (as ocp.arms.ik)
    error: ca.Function       # (q, Y) -> (e_full (k), e_r (s), J_r (s x nq))
    hessian: ca.Function     # (q, lam) -> d(J_r^T lam)/dq (nq x nq)
    newton: ca.Function      # (q, Y, lam) -> (e_r, J_r, d(J_r^T lam)/dq): one Newton step's data
    rates: ca.Function       # (q, lam, dq, dlam) -> (dJ_r dq (s), c (nq))


@caches.memoize("arms.ik_qp_tasks", 64)
def _pose_rows(arm: Arm, space: Space) -> _PoseRows:
    nq, rows = arm.nq, space.constrained_rows
    q, Y = ca.SX.sym("q", nq), ca.SX.sym("Y", space.n)
    U = ik_kit(arm, space).U  # raises ModelError if the arm cannot move every row
    s = U.shape[1]
    p, R = arm.fk(q)
    e_full = space.reduce6(space.pose_error(p, R, Y), rows)
    J_r = ca.DM(U).T @ arm.jacobian(q)[list(rows), :]
    lam, dq, dlam = ca.SX.sym("lam", s), ca.SX.sym("dq", nq), ca.SX.sym("dlam", s)
    Hc = ca.jacobian(J_r.T @ lam, q)
    # d/dt of the stationarity H_L dq + J_r^T dlam, less the terms in ddq and ddlam.
    curv = ca.jtimes(Hc @ dq + J_r.T @ dlam, ca.vertcat(q, lam), ca.vertcat(dq, dlam))
    name = arm.fk.name()
    return _PoseRows(
        U=U,
        error=ca.Function(f"{name}_qp_error", [q, Y], [e_full, ca.DM(U).T @ e_full, J_r],
                          ["q", "Y"], ["e", "e_r", "J_r"]),
        hessian=ca.Function(f"{name}_qp_hessian", [q, lam], [Hc], ["q", "lam"], ["H"]),
        newton=ca.Function(f"{name}_qp_newton", [q, Y, lam], [ca.DM(U).T @ e_full, J_r, Hc],
                           ["q", "Y", "lam"], ["e_r", "J_r", "H"]),
        rates=ca.Function(f"{name}_qp_rates", [q, lam, dq, dlam],
                          [ca.jtimes(J_r @ dq, q, dq), curv],
                          ["q", "lam", "dq", "dlam"], ["Jdot_dq", "c"]),
    )


def _residual(space: Space, e: np.ndarray) -> float:
    """Pose error (m or rad) of one full task error (as :func:`ocp.arms.ik._pose_residual`)."""
    return float(_pose_residual(space, np.asarray(e)[None, :])[0])


class _QP:
    """A dense proxsuite QP of fixed size, re-used along the samples with warm starts."""

    def __init__(self, n: int, n_eq: int, eps: float):
        self.qp = proxqp.dense.QP(n, n_eq, 0, True)
        self.qp.settings.eps_abs = eps
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.max_iter = 1000
        self.qp.settings.verbose = False
        self.ready = False

    def solve(self, H, g, A, b, lo, hi):
        """Solve; returns (x, y eq. multipliers, z box multipliers) or None if not solved.

        Warm-started from the previous result; a warm start that does not end solved is
        retried cold (a stale dual guess can make proxsuite's infeasibility test fire early).
        """
        args = (H, g, A, b, None, None, None, lo, hi)
        if not all(np.all(np.isfinite(x)) for x in (H, g, A, b)):
            self.ready = False  # NaN in: no QP (proxsuite would not return)
            return None
        if self.ready:
            self.qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self.qp.update(*args, update_preconditioner=True)
            self.qp.solve()
            if self.qp.results.info.status == proxqp.PROXQP_SOLVED:
                return self._result()
        self.qp.settings.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        self.qp.init(*args)
        self.qp.solve()
        self.ready = self.qp.results.info.status == proxqp.PROXQP_SOLVED
        return self._result() if self.ready else None

    def _result(self):
        r = self.qp.results
        return r.x.copy(), r.y.copy(), r.z.copy()


@dataclass
class _Solver:
    """The position iterations of one arm along one trajectory."""

    arm: Arm
    space: Space
    task: _PoseRows
    q_ref: np.ndarray
    tol: float
    polish_tol: float
    margin: _Margin

    def __post_init__(self):
        s, nq = self.task.U.shape[1], self.arm.nq
        self.newton = _QP(nq, s, 1e-14)
        self.lm = _QP(nq, 0, 1e-14)

    def evaluate(self, q, Y):
        e, e_r, J = self.task.error(q, Y)
        return np.asarray(e).ravel(), np.asarray(e_r).ravel(), np.asarray(J)

    def lagrangian_hessian(self, q, Hc, J) -> np.ndarray:
        """I + B + sym(Hc) + J_r^T J_r, Hc = d(J_r^T lam)/dq, B the margin barrier's (diagonal)
        Hessian: the posture problem's Hessian, made convex off the task rows (J_r^T J_r changes
        no solution of J_r dq = b); I + B + J_r^T J_r where the curvature makes it indefinite
        (far from the solution)."""
        base = np.eye(self.arm.nq) + np.diag(self.margin.derivatives(q)[1]) + J.T @ J
        H = base + 0.5 * (Hc + Hc.T)
        if np.linalg.eigvalsh(H)[0] <= 1e-9:
            return base
        return H

    def polish(self, q, lam, Y, lo, hi, iters: int = 60):
        """Newton QPs (SQP on the posture problem with the margin barrier) from q; (q, lam, z) at
        closure, or None."""
        q = self.margin.interior(q)
        for _ in range(iters):
            e_r, J, Hc = (np.asarray(x) for x in self.task.newton(q, Y, lam))
            e_r = e_r.ravel()
            H = self.lagrangian_hessian(q, Hc, J)
            g = q - self.q_ref + self.margin.derivatives(q)[0] + J.T @ e_r
            b_lo, b_hi = self.margin.step_bounds(q)
            sol = self.newton.solve(H, g, J, -e_r, np.maximum(lo - q, b_lo), np.minimum(hi - q, b_hi))
            if sol is None:
                return None
            dq, lam, z = sol
            q = self.margin.interior(np.clip(q + dq, lo, hi))
            if np.abs(dq).max() < 1e-11 and np.abs(e_r).max() < self.polish_tol:
                return q, lam, z
        return None

    def reach(self, q, Y, lo, hi, iters: int = 300):
        """Levenberg-Marquardt QPs from q (steps capped at 0.3); (q, z of the last step)."""
        nq, mu, z = self.arm.nq, 1e-3, np.zeros(self.arm.nq)
        _, e_r, J = self.evaluate(q, Y)
        empty = np.zeros((0, nq)), np.zeros(0)
        for _ in range(iters):
            if np.abs(e_r).max() < self.tol * 1e-3:
                break
            H = J.T @ J + (mu + 1e-6) * np.eye(nq)
            g = J.T @ e_r + 1e-6 * (q - self.q_ref)
            step_lo = np.maximum(lo - q, -0.3)
            step_hi = np.minimum(hi - q, 0.3)
            sol = self.lm.solve(H, g, *empty, step_lo, step_hi)
            if sol is None:
                mu *= 10
                continue
            q_new = np.clip(q + sol[0], lo, hi)
            _, e_new, J_new = self.evaluate(q_new, Y)
            if np.linalg.norm(e_new) < np.linalg.norm(e_r):
                q, e_r, J, z, mu = q_new, e_new, J_new, sol[2], max(mu / 10, 1e-12)
            else:
                mu *= 10
                if mu > 1e8:
                    break
        return q, z


def _kkt_solve(G, J, free, top, bottom):
    """Solve [[G_ff, J_f^T], [J_f, 0]] [x_f; mu] = [top_f; bottom] with x = 0 off ``free``."""
    nf, s = int(free.sum()), J.shape[0]
    K = np.block([[G[np.ix_(free, free)], J[:, free].T], [J[:, free], np.zeros((s, s))]])
    sol = np.linalg.lstsq(K, np.concatenate([top[free], bottom]), rcond=None)[0]
    x = np.zeros(G.shape[0])
    x[free] = sol[:nf]
    return x, sol[nf:]


def _rates(arm, task, margin, q, lam, J, Hc, H, at_lo, at_hi, v_r, a_r, qp_v):
    """(dq, ddq) at one sample, or None where the velocity QP has no solution.

    The QP (H: the convexified Lagrangian Hessian of :meth:`_Solver.lagrangian_hessian`) finds
    which joints on a position limit stay there (dq_j = 0) and bounds |dq| by the velocity
    limits.  With those joints fixed, dq and ddq then solve the position problem's stationarity
    q - q_ref + d beta/dq + J_r^T lam = 0 (beta the margin barrier) and the task J_r dq = v_r
    differentiated once and twice; the stationarity's Jacobian G = I + B + d(J_r^T lam)/dq is not
    symmetric (J_r is the geometric Jacobian), so this last step is a linear solve, not a QP.
    """
    nq = arm.nq
    vmax = np.where(np.isfinite(arm.velocity_limit), arm.velocity_limit, _BIG)
    lo = np.where(at_lo, 0.0, -vmax)
    hi = np.where(at_hi, 0.0, vmax)
    sol = qp_v.solve(H, -J.T @ v_r, J, v_r, lo, hi)
    if sol is None:
        return None
    free = ~((at_lo | at_hi) & (np.abs(sol[0]) < 1e-10))
    _, b2, b3 = margin.derivatives(q)
    G = np.eye(nq) + np.diag(b2) + Hc
    dq, dlam = _kkt_solve(G, J, free, np.zeros(nq), v_r)
    Jdot_dq, c = (np.asarray(x).ravel() for x in task.rates(q, lam, dq, dlam))
    ddq, _ = _kkt_solve(G, J, free, -c - b3 * dq ** 2, a_r - Jdot_dq)
    return dq, ddq


def inverse_kinematics_qp(arm: Arm, space: str | Space, t, Y, dY, ddY, *, tol: float = 1e-9,
                          sigma_tol: float = 1e-6, polish_tol: float = 1e-12,
                          q_reference=None, margin: float = MARGIN, kernel: bool = True) -> IKResult:
    """Joint trajectories on a node trajectory (eq. 258) within the joint limits.

    Parameters
    ----------
    arm : Arm
    space : {"line", "planar", "spatial"} or Space
    t : array_like, shape (N,)
        Times, s (increasing).
    Y, dY, ddY : array_like, shape (N, n)
        Node coordinates and their rates in ``space``'s convention (see :mod:`ocp.arms`).
    tol : float, optional
        Largest admissible pose error, m or rad.
    sigma_tol : float, optional
        Smallest admissible singular value of the task Jacobian.
    polish_tol : float, optional
        Pose error (m or rad, task rows) the Newton QPs close each sample to.
    q_reference : array_like, shape (nq,), optional
        Posture of the lower level; default ``arm.q_reference`` (``q_guess``, else the middle
        of the limits), as :func:`ocp.arms.inverse_kinematics`.  The first sample starts from
        ``arm.q_guess`` if given, else from it.
    margin : float, optional
        Width of the zone inside each finite position limit where the barrier acts, as a
        fraction of the joint's range (0.05: 0.29 rad on a Panda's wrist).
    kernel : bool, optional
        Run the per-sample loop in the compiled kernel (:mod:`ocp.arms.ik_kernel`, the default;
        the same joints to round-off); False runs the reference path in Python.

    Returns
    -------
    IKResult
        ``(q, dq, ddq, residual)`` as :func:`ocp.arms.inverse_kinematics`.

    Raises
    ------
    ModelError
        A sample the limits block (naming arm, time, joint and limit), out of reach, or at a
        singular task Jacobian.
    ValueError
        Arrays of the wrong shape, unknown space.

    Notes
    -----
    The position limits bound q at every sample, the velocity limits bound the mean joint
    speed from one sample to the next and dq at each sample.  See the module docstring.
    """
    space, t, Y, dY, ddY = task_samples(space, t, Y, dY, ddY)
    n, nq = space.n, arm.nq
    task = _pose_rows(arm, space)
    q_ref = arm.q_reference if q_reference is None else np.asarray(q_reference, float).ravel()
    if q_ref.shape != (nq,):
        raise ValueError(f"q_reference: expected {nq} values, got {q_ref.size}")
    if not 0.0 < margin < 0.5:
        raise ValueError(f"margin: expected a fraction of the joint range in (0, 0.5), got {margin}")
    solver = _Solver(arm, space, task, q_ref, tol, polish_tol, _Margin.of(arm, margin))
    lower = np.where(np.isfinite(arm.position_lower), arm.position_lower, -_BIG)
    upper = np.where(np.isfinite(arm.position_upper), arm.position_upper, _BIG)
    vmax = np.where(np.isfinite(arm.velocity_limit), arm.velocity_limit, _BIG)
    v_r, a_r = _task_rates(space, dY) @ task.U, _task_rates(space, ddY) @ task.U
    q = np.clip(arm.q_guess if arm.q_guess is not None else q_ref, lower, upper)
    if kernel:
        return kernel_inverse_kinematics(arm, space, task, solver.margin, q_ref, q, (lower, upper, vmax), t, Y,
                                         v_r, a_r, tol=tol, sigma_tol=sigma_tol, polish_tol=polish_tol)
    N, s = len(t), task.U.shape[1]
    q_all, lam_all = np.empty((N, nq)), np.empty((N, s))
    at_lo, at_hi = np.zeros((N, nq), bool), np.zeros((N, nq), bool)
    lam = np.zeros(s)
    for k in range(N):
        lo, hi = lower, upper
        if k > 0:
            reach = vmax * (t[k] - t[k - 1])
            lo, hi = np.maximum(lower, q - reach), np.minimum(upper, q + reach)
        out = solver.polish(q, lam, Y[k], lo, hi) if k > 0 else None
        if out is None:
            q_lm, z = solver.reach(q, Y[k], lo, hi)
            out = solver.polish(q_lm, np.zeros(s), Y[k], lo, hi)
            if out is None:
                err = _residual(space, solver.evaluate(q_lm, Y[k])[0])
                raise position_failure(arm, t[k], err, tol, polish_tol, q_lm, lo, hi, z)
        q, lam, _ = out
        q_all[k], lam_all[k] = q, lam
        at_lo[k], at_hi[k] = q <= lower + 1e-12, q >= upper - 1e-12

    residuals = np.array([_residual(space, solver.evaluate(qk, yk)[0])
                          for qk, yk in zip(q_all, Y)])
    check_pose_errors(arm, t, residuals, tol)
    for k, qk in enumerate(q_all):
        sigma = np.linalg.svd(solver.evaluate(qk, Y[k])[2], compute_uv=False).min()
        if sigma < sigma_tol:
            raise singular(arm, t[k], sigma, sigma_tol)

    dq_all, ddq_all = np.empty((N, nq)), np.empty((N, nq))
    qp_v = _QP(nq, s, 1e-14)
    for k in range(N):
        J = solver.evaluate(q_all[k], Y[k])[2]
        Hc = np.asarray(task.hessian(q_all[k], lam_all[k]))
        H = solver.lagrangian_hessian(q_all[k], Hc, J)
        out = _rates(arm, task, solver.margin, q_all[k], lam_all[k], J, Hc, H, at_lo[k], at_hi[k], v_r[k], a_r[k],
                     qp_v)
        if out is None or np.any(np.abs(out[0]) > vmax * (1 + 1e-9)):
            wanted = out[0] if out is not None else np.linalg.lstsq(J, v_r[k], rcond=None)[0]
            raise too_fast(arm, t[k], wanted, vmax)
        dq_all[k], ddq_all[k] = out
    return IKResult(q=q_all, dq=dq_all, ddq=ddq_all, residual=float(residuals.max()))
