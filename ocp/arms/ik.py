"""Inverse kinematics (258): joint trajectories that put an arm's node frame on a node trajectory.

The rows an arm follows are its space's task rows (:class:`ocp.core.space.Space`): line z; planar
(x, z, theta) plus the rotations about world x and z, which must stay zero (the node stays in
the plane; its world y is free); spatial all six.  The orientation rows of velocities and
accelerations are the world angular velocity and acceleration.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.errors import ModelError
from ocp.core.space import Space
from ocp.arms.model import Arm, batch, function_name

__all__ = ["IKResult", "forward_kinematics", "inverse_kinematics", "as_space"]


def as_space(space: str | Space) -> Space:
    """The :class:`~ocp.core.space.Space` of a name (or the space itself); ValueError otherwise."""
    return space if isinstance(space, Space) else Space.of(space)


def task_samples(space, t, Y, dY, ddY):
    """``(Space, t, Y, dY, ddY)`` as float arrays, a row per sample, each of the space's width.

    Raises
    ------
    ValueError
        An array of the wrong shape, or an unknown space.
    """
    space = as_space(space)
    t = np.asarray(t, dtype=float).ravel()
    Y, dY, ddY = (np.asarray(a, dtype=float) for a in (Y, dY, ddY))
    Y, dY, ddY = (a[:, None] if a.ndim == 1 else a for a in (Y, dY, ddY))
    for label, a in (("Y", Y), ("dY", dY), ("ddY", ddY)):
        if a.shape != (len(t), space.n):
            raise ValueError(f"{label}: expected shape ({len(t)}, {space.n}) for space {space.name!r}, "
                             f"got {a.shape}")
    return space, t, Y, dY, ddY


def _task_rates(space: Space, dY: np.ndarray) -> np.ndarray:
    """Node velocities or accelerations (N, n) as constrained rows (N, k): the fixed rows are 0."""
    return np.column_stack([dY, np.zeros((dY.shape[0], len(space.fixed_rows)))])


def _random_configs(arm: Arm, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.clip(arm.position_lower, -np.pi, np.pi)
    hi = np.clip(arm.position_upper, -np.pi, np.pi)
    return lo + (hi - lo) * rng.random((count, arm.nq))


@dataclass(frozen=True, eq=False)
class _Kit:
    """CasADi functions of the IK of one arm in one space (see :func:`inverse_kinematics`)."""

    U: np.ndarray            # (k, s) basis of the task rows the arm can move
    redundant: bool          # s < nq
    error: ca.Function       # (q, Y) -> e_full (k)
    error_r: ca.Function     # (q, Y) -> U^T e_full (s)
    jac_r: ca.Function       # (q) -> U^T J_task (s x nq)
    solve: ca.Function       # rootfinder, (x0, p) -> x
    rates: ca.Function       # (x, xd) -> (Gx, C): Gx xd' = rhs - C


@caches.memoize("arms.ik_kits", 64)
def ik_kit(arm: Arm, space: Space) -> _Kit:
    """The CasADi functions of the IK (258) of ``arm`` in ``space`` (cached): the task basis, the
    pose error, the reduced Jacobian, the root finder and the rate equations ``G_x ẋ = rhs − C``."""
    nq, rows = arm.nq, space.constrained_rows
    q, Y = ca.SX.sym("q", nq), ca.SX.sym("Y", space.n)
    p, R = arm.fk(q)
    J_task = arm.jacobian(q)[list(rows), :]
    jac_task = ca.Function("J_task", [q], [J_task])
    stacked = np.hstack([np.asarray(jac_task(c)) for c in _random_configs(arm, 12)])
    Us, sv, _ = np.linalg.svd(stacked, full_matrices=False)
    s = int(np.sum(sv > 1e-9 * max(sv[0], 1.0)))
    if s > nq:
        raise ModelError(
            f"arm {arm.name!r}: its {nq} joints move {s} of the coordinates that the {space.name!r} "
            f"space constrains; it cannot follow a general node trajectory")
    U = Us[:, :s]
    Ud = ca.DM(U)
    e_full = space.reduce6(space.pose_error(p, R, Y), rows)
    e_r = Ud.T @ e_full
    J_r = Ud.T @ J_task
    error = ca.Function(f"{arm.fk.name()}_ik_error", [q, Y], [e_full], ["q", "Y"], ["e"])
    error_r = ca.Function("ik_error_r", [q, Y], [e_r], ["q", "Y"], ["e"])
    jac_r = ca.Function("ik_jac_r", [q], [J_r], ["q"], ["J"])
    opts = {"abstol": 1e-13, "abstolStep": 1e-15, "max_iter": 30, "error_on_fail": False}
    if s == nq:
        G = ca.Function("ik_residual", [q, Y], [e_r])
        x, xd = q, ca.SX.sym("dq", nq)
        Gx = J_r
    else:
        # Redundant: q is the configuration nearest to q_ref on the task manifold, i.e. the KKT
        # point of min |q - q_ref|^2 / 2 s.t. e_r(q) = 0: q - q_ref + J_r^T lam = 0.
        lam, q_ref = ca.SX.sym("lam", s), ca.SX.sym("q_ref", nq)
        x = ca.vertcat(q, lam)
        stat = q - q_ref + J_r.T @ lam
        G = ca.Function("ik_residual", [x, ca.vertcat(Y, q_ref)], [ca.vertcat(stat, e_r)])
        xd = ca.SX.sym("xd", nq + s)
        Gx = ca.blockcat([[ca.SX.eye(nq) + ca.jacobian(J_r.T @ lam, q), J_r.T],
                          [J_r, ca.SX.zeros(s, s)]])
    solve = ca.rootfinder(f"{function_name(arm.name)}_ik", "fast_newton", G, opts)
    C = ca.jtimes(Gx @ xd, x, xd)
    rates = ca.Function("ik_rates", [x, xd], [Gx, C], ["x", "xd"], ["Gx", "C"])
    return _Kit(U=U, redundant=s < nq, error=error, error_r=error_r, jac_r=jac_r,
                solve=solve, rates=rates)


def _pose_residual(space: Space, e: np.ndarray) -> np.ndarray:
    """Per-sample pose error from task errors (N, k): max of |position| (m) and angle (rad)."""
    npos = space.position_dim  # the constrained rows start with the positions
    pos = np.abs(e[:, :npos]).max(axis=1)
    if space.rotation_dim == 0:
        return pos
    rot = 2 * np.arctan(np.linalg.norm(e[:, npos:], axis=1) / 2)  # angle, from 2 tan(angle/2)
    return np.maximum(pos, rot)


def forward_kinematics(arm: Arm, space: str | Space, q) -> np.ndarray:
    """Node coordinates (N, n) of the configurations ``q`` (N, nq), in ``space``'s convention.

    ``line``: z; ``planar``: (x, z, theta) with theta from the node rotation (assumed a rotation
    about y); ``spatial``: (x, y, z, rotation vector).
    """
    space = as_space(space)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    p, R = batch(arm.fk, q)
    return space.pose_of_frame(p, R)


class IKResult(NamedTuple):
    """Joint trajectories from :func:`inverse_kinematics`.

    Attributes
    ----------
    q, dq, ddq : numpy.ndarray, shape (N, nq)
        Joint positions (rad or m), velocities and accelerations.
    residual : float
        Largest pose error over all samples: position (m) or rotation angle (rad), whichever
        is larger, including the rows the arm cannot move (e.g. in-plane rotation).
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    residual: float


def _sigma_min(kit: _Kit, q: np.ndarray) -> np.ndarray:
    (J,) = batch(kit.jac_r, q)
    J = J.reshape(q.shape[0], -1, q.shape[1])
    if min(J.shape[1:]) == 1:  # one row or one column: its only singular value is its norm
        return np.linalg.norm(J.reshape(q.shape[0], -1), axis=1)
    return np.linalg.svd(J, compute_uv=False).min(axis=1)


def _out_of_reach(arm: Arm, t: float, sigma: float, err: float) -> ModelError:
    return ModelError(
        f"arm {arm.name!r}: inverse kinematics failed at t = {t:.6g} s: pose error {err:.3g} "
        f"(m/rad), smallest singular value of the task Jacobian {sigma:.3g}: the target is out "
        f"of reach or the arm is at a singularity")


def _first_sample(arm: Arm, kit: _Kit, Y0: np.ndarray, q0: np.ndarray, tol: float):
    """Levenberg-Marquardt from ``q0`` onto the task manifold at one sample.

    Steps are capped at 0.3 (rad or m) so that a far guess does not wander off into another
    branch; revolute angles end within half a turn of the reference configuration.
    """
    q, mu = q0.copy(), 1e-3
    e = np.asarray(kit.error_r(q, Y0)).ravel()
    for _ in range(300):
        if np.abs(e).max() < tol * 1e-3:
            break
        J = np.asarray(kit.jac_r(q))
        step = np.linalg.solve(J.T @ J + mu * np.eye(arm.nq), -J.T @ e)
        q_new = q + step * min(1.0, 0.3 / max(np.abs(step).max(), 1e-300))
        e_new = np.asarray(kit.error_r(q_new, Y0)).ravel()
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, mu = q_new, e_new, max(mu / 10, 1e-12)
        else:
            mu *= 10
            if mu > 1e8:
                break
    revolute = ~np.asarray(arm.prismatic)
    ref = arm.q_reference
    q[revolute] = ref[revolute] + (q[revolute] - ref[revolute] + np.pi) % (2 * np.pi) - np.pi
    return q


def inverse_kinematics(arm: Arm, space: str | Space, t, Y, dY, ddY, *, tol: float = 1e-9,
                       sigma_tol: float = 1e-6) -> IKResult:
    """Joint trajectories that put the arm's node frame on a node trajectory (eq. 258).

    Parameters
    ----------
    arm : Arm
    space : {"line", "planar", "spatial"} or Space
    t : array_like, shape (N,)
        Times, s (for messages).
    Y, dY, ddY : array_like, shape (N, n)
        Node coordinates and their rates in ``space``'s convention (module docstring).
    tol : float, optional
        Largest admissible pose error, m or rad.
    sigma_tol : float, optional
        Smallest admissible singular value of the task Jacobian (m or rad per rad or m).

    Returns
    -------
    IKResult
        ``(q, dq, ddq, residual)``.

    Raises
    ------
    ModelError
        The target is out of reach (pose error above ``tol``) or the task Jacobian is singular
        at some sample; the message names the arm, the time and the smallest singular value.

    Notes
    -----
    Positions are solved sample by sample with Newton's method (CasADi's ``fast_newton``
    rootfinder run by ``mapaccum``, each sample warm-started at the previous one; the first
    from ``q_guess`` by Levenberg-Marquardt; every sample's pose error is checked afterwards,
    and a sample Newton missed restarts by Levenberg-Marquardt).  Only the task rows the arm can move are solved for (found from the
    Jacobian's column space at random configurations; a planar arm in ``planar`` cannot rotate
    about x or z, so those rows are checked, not solved).

    Velocities and accelerations follow from ``J dq = dY`` and ``J ddq = ddY - dJ dq``.

    **Redundancy rule.**  When the arm has more joints than movable task rows (e.g. a 3R arm in
    ``line``), q(t) is the configuration nearest to ``q_ref`` (``q_guess``, else the mid-point
    of the joint limits) on the task manifold: the KKT point of ``min |q - q_ref|^2 / 2``
    subject to the task, i.e. ``q - q_ref + J^T lam = 0``.  dq and ddq are the exact time
    derivatives of that q(t) (the KKT system differentiated once and twice), so they are
    consistent with q; dq is the minimum-norm solution of J dq = dY corrected by the
    null-space motion that keeps q nearest to q_ref.
    """
    space, t, Y, dY, ddY = task_samples(space, t, Y, dY, ddY)
    kit = ik_kit(arm, space)
    X = _newton_positions(arm, space, kit, t, Y, tol)
    return _newton_rates(arm, space, kit, t, Y, dY, ddY, X, sigma_tol)


def inverse_kinematics_if(arm: Arm, space: str | Space, t, Y, dY, ddY, accept, *,
                          tol: float = 1e-9, sigma_tol: float = 1e-6) -> IKResult | None:
    """:func:`inverse_kinematics`, or None as soon as its positions q (N, nq) fail ``accept(q)``
    (before the singular values and the rates, which are then not computed)."""
    space, t, Y, dY, ddY = task_samples(space, t, Y, dY, ddY)
    kit = ik_kit(arm, space)
    X = _newton_positions(arm, space, kit, t, Y, tol, accept)
    if X is None:
        return None
    return _newton_rates(arm, space, kit, t, Y, dY, ddY, X, sigma_tol)


_CHUNK = 128  # samples per step of a position pass that can stop early (the same solves, in order)


def _newton_positions(arm: Arm, space: Space, kit: _Kit, t, Y, tol: float, accept=None) -> np.ndarray | None:
    """The positions of :func:`inverse_kinematics` (with the multipliers of a redundant arm), (N, nq [+ s]).

    With ``accept`` (a property every sample must have, of q rows (k, nq)): None as soon as the
    samples solved so far fail it.  The pass then runs in steps of ``_CHUNK`` samples, each
    started from its predecessor's last solution, so that its numbers are those of one pass."""
    N, nq = len(t), arm.nq
    q_ref = arm.q_reference
    q_start = arm.q_guess if arm.q_guess is not None else q_ref

    def params(k0: int, k1: int) -> np.ndarray:
        P = Y[k0:k1]
        return np.hstack([P, np.tile(q_ref, (k1 - k0, 1))]) if kit.redundant else P

    def initial(q: np.ndarray) -> np.ndarray:
        if not kit.redundant:
            return q
        J = np.asarray(kit.jac_r(q))
        lam = np.linalg.lstsq(J.T, -(q - q_ref), rcond=None)[0]
        return np.concatenate([q, lam])

    X = np.empty((N, nq + (kit.U.shape[1] if kit.redundant else 0)))
    k = checked = 0
    step = N if accept is None else _CHUNK
    x_prev = initial(_first_sample(arm, kit, Y[0], q_start, tol))
    while k < N:
        if accept is not None and k > checked:  # the rows solved since the last check are final
            if not accept(X[checked:k, :nq]):
                return None
            checked = k
        k1 = min(N, k + step)
        acc = kit.solve.mapaccum(k1 - k)
        X[k:k1] = np.asarray(acc(x_prev, params(k, k1).T)).T
        (e,) = batch(kit.error, X[k:k1, :nq], Y[k:k1])
        bad = np.flatnonzero(~(_pose_residual(space, e) <= tol))
        if bad.size == 0:
            x_prev, k = X[k1 - 1], k1
            continue
        # A sample that Newton did not reach from its predecessor: restart there by LM.
        k_bad = k + int(bad[0])
        q_seed = X[k_bad - 1, :nq] if k_bad > 0 else q_start
        x_lm = initial(_first_sample(arm, kit, Y[k_bad], q_seed, tol))
        x_retry = np.asarray(kit.solve(x_lm, params(k_bad, k_bad + 1).T)).ravel()
        if not np.all(np.isfinite(x_retry)):  # Newton broke down (a singular step): report where LM got
            x_retry = x_lm
        (e1,) = batch(kit.error, x_retry[None, :nq], Y[k_bad:k_bad + 1])
        err = float(_pose_residual(space, e1)[0])
        if not err <= tol:
            sigma = float(_sigma_min(kit, x_retry[None, :nq])[0])
            raise _out_of_reach(arm, t[k_bad], sigma, err)
        X[k_bad], x_prev, k = x_retry, x_retry, k_bad + 1

    if accept is not None and checked < N and not accept(X[checked:, :nq]):
        return None
    return X


def _newton_rates(arm: Arm, space: Space, kit: _Kit, t, Y, dY, ddY, X, sigma_tol: float) -> IKResult:
    """:func:`inverse_kinematics`'s result from its positions X: the singular values checked, the rates."""
    N, nq = len(t), arm.nq
    q = X[:, :nq]
    sigma = _sigma_min(kit, q)
    low = np.flatnonzero(sigma < sigma_tol)
    if low.size:
        raise ModelError(
            f"arm {arm.name!r}: singular task Jacobian at t = {t[low[0]]:.6g} s (smallest "
            f"singular value {sigma[low[0]]:.3g} < {sigma_tol:g})")
    (e,) = batch(kit.error, q, Y)
    residual = float(_pose_residual(space, e).max())

    U = kit.U
    v_r = _task_rates(space, dY) @ U
    a_r = _task_rates(space, ddY) @ U
    zeros = np.zeros((N, X.shape[1] - v_r.shape[1]))
    rhs_v = np.hstack([zeros, v_r]) if kit.redundant else v_r
    Gx, _ = batch(kit.rates, X, np.zeros_like(X))
    Gx = Gx.reshape(N, X.shape[1], X.shape[1])
    Xd = np.linalg.solve(Gx, rhs_v[..., None])[..., 0]
    _, C = batch(kit.rates, X, Xd)
    rhs_a = (np.hstack([zeros, a_r]) if kit.redundant else a_r) - C
    Xdd = np.linalg.solve(Gx, rhs_a[..., None])[..., 0]
    return IKResult(q=q.copy(), dq=Xd[:, :nq].copy(), ddq=Xdd[:, :nq].copy(), residual=residual)

