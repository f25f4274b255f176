"""Load distribution (``forces: distributed``), first stage: the followers' forces by one QP per output sample.

In a motion phase with ``forces: distributed`` (m ≥ 3 contacts) the follower forces are chosen at
every output sample t_k by the QP, in the followers' world wrenches x = (F_f) (N, N·m)::

    min  ½ Σ_f |W^½ (Q(t_k) F_f − ŵ_f)|²                      (keep the squeeze)
    s.t. F_L = T_L⁻¹ (b(t_k) − Σ_f T_f F_f)                  (the object's Newton–Euler, closed by the leader)
         d_cᵀ f_c ≥ s_min            for every contact c     (compressive squeeze)
         −τ_max ≤ τ₀,c + B_c F_c ≤ τ_max  for every arm        (torque limits, (259) linear in F)

with Q the world → object-frame map of a wrench (the object's rotation), ŵ_f the follower's
object-frame wrench at the end of the gripping phase before (the spec's desired internal, squeeze,
forces), W = diag(``distribution.weights``), T_c the transport of a wrench from node c's origin to
the object's origin, b the object's inertial wrench less its weight, d_c the unit vector from
contact c's node to the object's origin (f_c its force part), τ₀,c = RNEA(q, q̇, q̈) the arm's
torques without contact wrench and B_c = J_cᵀ (the node Jacobian; the contact applies F_c to the
network, the tool receives −F_c).  The leader is eliminated, so the equation holds to rounding;
each QP is a ``proxsuite.proxqp.dense.QP`` warm-started from the previous sample's solution.

The arm motions (q, q̇, q̈) and the node positions in T_c and d_c are those of the nominal the
distribution starts from (the phase read as ``coordinated``).  The chosen forces are then the
phase's follower forces in the task's force schedule (a C² spline through the samples,
:mod:`ocp.distribution.schedule`); the node motion follows from the task as usual, which moves the
nodes (and the arms) slightly (see :func:`ocp.distribution.distributed_forces`).  Contact node
masses are left out of the object's equation (exact for massless contacts).

Everything is read from the :class:`~ocp.model.system.System`: its nodes, phases, arms (loaded
once) and the ``distribution`` options (``min_squeeze``, ``weights``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from proxsuite import proxqp

from ocp.arms.model import batch
from ocp.core.space import Space
from ocp.errors import SolveError
from ocp.model.system import System

__all__ = ["Distribution", "PhaseQP", "SampleQP", "distribute", "effort_limits", "object_equation", "worst_excess"]


def _transport(space: Space, r: np.ndarray) -> np.ndarray:
    """n × n map of a wrench at a point ``r`` (m, from the object's origin) to the object's origin."""
    if space.name == "line":
        return np.eye(1)
    if space.name == "planar":  # (f_x, f_z, m_y): m_y += r_z f_x − r_x f_z
        return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [r[1], -r[0], 1.0]])
    rx = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return np.block([[np.eye(3), np.zeros((3, 3))], [rx, np.eye(3)]])


def object_equation(system: System, Y, dY, ddY):
    """The object's Newton–Euler equation ``Σ_c T_c F_c = b`` at every sample.

    Parameters
    ----------
    system : System
    Y, dY, ddY : numpy.ndarray, shape (N, n·nodes)
        Stacked node poses and rates (m, rad; per s, per s²).

    Returns
    -------
    T : numpy.ndarray, shape (N, m, n, n)
        Per contact (spec order) the wrench transport to the object's origin.
    b : numpy.ndarray, shape (N, n)
        The object's inertial wrench less its weight (N, N·m).
    """
    model, space, n = system.model, system.space, system.n
    N, obj = Y.shape[0], model.slice(system.object)
    nu = np.asarray(model.twist.map(N)(Y.T, dY.T)).T
    dnu = np.asarray(model.twist_dot.map(N)(Y.T, dY.T, ddY.T)).T
    inertial = np.asarray(model.inertial.map(N)(Y.T, nu.T, dnu.T)).T[:, obj]
    b = inertial - model.G[obj]
    pos = space.position_dim
    T = np.empty((N, len(system.contacts), n, n))
    for c, contact in enumerate(system.contacts):
        r = Y[:, model.slice(contact)][:, :pos] - Y[:, obj][:, :pos]
        for k in range(N):
            T[k, c] = _transport(space, r[k])
    return T, b


class _WarmQP:
    """A dense proxsuite QP with inequality rows only, warm-started along the samples."""

    def __init__(self, n: int, n_in: int):
        self.qp = proxqp.dense.QP(n, 0, n_in)
        self.eps = 1e-12  # an active bound is then met to ~1e-8 of its value
        self.qp.settings.eps_abs = self.eps
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.max_iter = 10000
        self.ready = False

    def solve(self, H, g, C, lo, hi):
        """(x, z inequality multipliers, iterations), or the proxsuite status if it did not solve.

        Warm-started from the previous sample; then cold; then cold with ε_abs relaxed to 1e-9
        (10⁻¹² is near rounding for forces of 10² N and can run out of iterations).
        """
        if self.ready:
            self.qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self.qp.update(H, g, None, None, C, lo, hi, update_preconditioner=True)
            self.qp.solve()
            if self.qp.results.info.status == proxqp.PROXQP_SOLVED:
                return self._result()
        for eps in (self.eps, 1e-9):
            self.qp.settings.eps_abs = eps
            self.qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
            self.qp.init(H, g, None, None, C, lo, hi)
            self.qp.solve()
            self.ready = self.qp.results.info.status == proxqp.PROXQP_SOLVED
            self.qp.settings.eps_abs = self.eps
            if self.ready:
                return self._result()
        return self.qp.results.info.status

    def _result(self):
        r = self.qp.results
        return r.x.copy(), r.z.copy(), int(r.info.iter)


@dataclass
class Distribution:
    """The per-sample QP's solution on the samples ``t``.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times, s.
    forces : dict of str to numpy.ndarray, shape (N, n)
        World wrench of every contact (the leader's from the object's equation), N and N·m.
    torques : dict of str to numpy.ndarray, shape (N, nq)
        The arms' torques (259) at those forces, N·m or N (arm-motion of the starting nominal).
    multipliers : numpy.ndarray, shape (N, rows)
        The QP's inequality multipliers; ``labels`` names the rows.
    labels : tuple of str
        ``squeeze.<contact>`` and ``torque.<contact>.<joint>`` rows.
    objective : numpy.ndarray, shape (N,)
        ½ Σ_f |W^½ (Q F_f − ŵ_f)|² at the solution (N², (N·m)² weighted).
    iterations : numpy.ndarray, shape (N,)
        proxsuite's iterations per sample.
    seconds : float
        Wall time of the QPs.
    residual : dict
        ``object_equation_relative``; after the second stage also ``torque_excess_relative``.
    passes : int
        Whole-horizon QPs of :mod:`ocp.distribution.horizon` (0: the per-sample QP's forces
        keep the written torques within the limits).
    limits : dict of str to numpy.ndarray, shape (nq,)
        The arms' effort limits (N·m or N; 1e20 where none is given).
    rest : (bool, bool)
        Whether the whole-horizon stage held the forces stationary at the phase's start and end
        (:mod:`ocp.distribution.smoothing`); the schedule's splines are clamped there.
    stage : dict
        The whole-horizon stage's record for summary.json (empty where it did not run): its
        passes, the seconds of each (QP and book), the smoothing time and the end conditions.
    """

    t: np.ndarray
    forces: dict
    torques: dict
    multipliers: np.ndarray
    labels: tuple
    objective: np.ndarray
    iterations: np.ndarray
    seconds: float
    residual: dict = field(default_factory=dict)
    passes: int = 0
    limits: dict = field(default_factory=dict)
    rest: tuple = (False, False)
    stage: dict = field(default_factory=dict)

    def active(self, label: str, tol: float = 1e-6) -> np.ndarray:
        """Samples where the row ``label`` is active (nonzero multiplier)."""
        return np.abs(self.multipliers[:, self.labels.index(label)]) > tol

    def worst_excess(self) -> tuple[float, str, float, float]:
        """The largest (|τ| − limit)/limit of ``torques`` (:func:`worst_excess`), as
        (relative, ``"<contact>.<joint>"``, the limit (N·m or N), the time (s))."""
        rel, c, k, j = worst_excess(self.torques, self.limits)
        joint = [lab for lab in self.labels if lab.startswith(f"torque.{c}.")][j].removeprefix("torque.")
        return rel, joint, float(self.limits[c][j]), float(self.t[k])

    @property
    def deviation(self) -> float:
        """∫ Σ_f (Q F_f − ŵ_f)ᵀ W (Q F_f − ŵ_f) dt, N²·s: twice the per-sample objective,
        trapezoidal rule on ``t``; the unit and the integral of
        :func:`ocp.distribution.measures.squeeze_deviation`."""
        return float(np.trapezoid(2.0 * self.objective, self.t))


def _arm_data(system: System, nominal, space: Space, idx):
    """Per contact with an arm: (arm, τ₀ (N, nq), B (N, nq, n)) at the nominal's joints."""
    E = space.embed6(np.eye(space.n))  # (n, 6): space coordinates → world 6-wrench rows
    out = {}
    for c in system.armed:
        arm = system.arms[c]
        q, dq, ddq = (np.column_stack([nominal.columns[f"{k}.{c}.{j}"][idx] for j in arm.joint_names])
                      for k in ("q", "dq", "ddq"))
        (tau0,) = batch(arm.rnea, q, dq, ddq)
        (J,) = batch(arm.jacobian, q)
        J = J.reshape(q.shape[0], 6, arm.nq)
        out[c] = (arm, tau0, np.einsum("nri,sr->nis", J, E))
    return out


@dataclass
class SampleQP:
    """One sample's QP in x = (F_f) (N, N·m): ½ xᵀHx + gᵀx, lo ≤ C x ≤ hi; every contact's wrench
    is F_c = a_c + A_c x (the leader's from the object's equation); rows as ``PhaseQP.labels``."""

    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    A: dict
    a: dict
    Q: np.ndarray


class PhaseQP:
    """The per-sample QPs (module docstring) of motion phase ``phase`` on a nominal's motion.

    The node poses and rates of ``nominal`` give the object's equation (T_c, b), the frame Q and
    the squeeze directions; its joint columns give τ₀ and B = Jᵀ; ŵ_f is read at its end of
    gripping.  :meth:`sample` is one sample's QP, :meth:`result` the :class:`Distribution` of
    chosen x per sample.
    """

    def __init__(self, system: System, nominal, phase: int):
        model, space, n = system.model, system.space, system.n
        self.system, self.model, self.space, self.n, self.phase = system, model, space, n, phase
        self.names, self.followers = system.contacts, system.followers
        t0, t1 = system.phases[phase].t0, system.phases[phase].t1
        self.idx = np.flatnonzero((nominal.t >= t0 - 1e-12) & (nominal.t <= t1 + 1e-12))
        self.t = nominal.t[self.idx]
        self.Y, dY, ddY = (np.hstack([nominal.block(b, nm) for nm in model.names])[self.idx] for b in ("Y", "dY", "ddY"))
        self.T, self.b = object_equation(system, self.Y, dY, ddY)
        # desired internal wrenches: the followers' object-frame wrenches at the end of gripping
        k_grip = int(np.argmin(np.abs(nominal.t - t0)))
        R_grip = space.frame(nominal.block("Y", system.object)[k_grip])[1]
        self.w_hat = {f: np.asarray(space.wrench_in_frame(R_grip, nominal.block("F", f)[k_grip]), float).ravel()
                      for f in self.followers}
        w = system.distribution.weights
        self.W = np.diag(np.asarray(w, float)[:n] if len(w) >= n else np.ones(n))
        self.arms = _arm_data(system, nominal, space, self.idx)
        self.nx = n * len(self.followers)
        labels = [f"squeeze.{c}" for c in self.names]
        for c, (arm, _, _) in self.arms.items():
            labels += [f"torque.{c}.{j}" for j in arm.joint_names]
        self.labels = tuple(labels)

    def sample(self, k: int) -> SampleQP:
        space, n, nx, system, model = self.space, self.n, self.nx, self.system, self.model
        obj = model.slice(system.object)
        R0 = space.frame(self.Y[k, obj])[1]
        Q = np.column_stack([np.asarray(space.wrench_in_frame(R0, e), float).ravel() for e in np.eye(n)])
        TL_inv = np.linalg.inv(self.T[k, self.names.index(system.leader)])
        A, a = {}, {}
        for j, f in enumerate(self.followers):
            A[f] = np.zeros((n, nx))
            A[f][:, j * n:(j + 1) * n] = np.eye(n)
            a[f] = np.zeros(n)
        A[system.leader] = -TL_inv @ np.hstack([self.T[k, self.names.index(f)] for f in self.followers])
        a[system.leader] = TL_inv @ self.b[k]
        H, g = np.zeros((nx, nx)), np.zeros(nx)
        for j, f in enumerate(self.followers):
            s = slice(j * n, (j + 1) * n)
            H[s, s] = Q.T @ self.W @ Q
            g[s] = -Q.T @ self.W @ self.w_hat[f]
        rows, lo, hi = [], [], []
        pos = space.position_dim
        for c in self.names:
            r = self.Y[k, obj][:pos] - self.Y[k, model.slice(c)][:pos]
            d = np.zeros(n)
            d[:pos] = r / np.linalg.norm(r)
            rows.append(d @ A[c])
            lo.append(system.distribution.min_squeeze - d @ a[c])
            hi.append(1e20)
        for c, (arm, tau0, B) in self.arms.items():
            lim = effort_limits(arm)
            base = tau0[k] + B[k] @ a[c]
            rows += list(B[k] @ A[c])
            lo += list(-lim - base)
            hi += list(lim - base)
        return SampleQP(H, g, np.array(rows), np.array(lo), np.array(hi), A, a, Q)

    def result(self, X, z, iterations, seconds: float) -> Distribution:
        """The :class:`Distribution` of x per sample (X: (N, nx)), multipliers z (N, rows)."""
        N, n = len(self.t), self.n
        forces = {c: np.empty((N, n)) for c in self.names}
        torques = {c: np.empty((N, a[0].nq)) for c, a in self.arms.items()}
        objective = np.empty(N)
        for k in range(N):
            qp = self.sample(k)
            for c in self.names:
                forces[c][k] = qp.a[c] + qp.A[c] @ X[k]
            for c, (arm, tau0, B) in self.arms.items():
                torques[c][k] = tau0[k] + B[k] @ forces[c][k]
            dev = [qp.Q @ forces[f][k] - self.w_hat[f] for f in self.followers]
            objective[k] = 0.5 * sum(e @ self.W @ e for e in dev)
        lhs = np.einsum("kcij,kcj->ki", self.T, np.stack([forces[c] for c in self.names], axis=1))
        scale = max(float(np.abs(self.b).max()), max(float(np.abs(F).max()) for F in forces.values()), 1.0)
        return Distribution(t=self.t, forces=forces, torques=torques, multipliers=np.asarray(z), labels=self.labels,
                            objective=objective, iterations=np.asarray(iterations), seconds=seconds,
                            residual={"object_equation_relative": float(np.abs(lhs - self.b).max() / scale)},
                            limits={c: effort_limits(arm) for c, (arm, _, _) in self.arms.items()})


def worst_excess(torques: dict, limits: dict) -> tuple[float, str, int, int]:
    """The largest (|τ| − limit)/limit over a phase's samples after its first (the end of
    gripping, whose forces are prescribed), every arm and joint: (relative, contact, sample, joint)."""
    worst = (-np.inf, "", 0, 0)
    for c, tau in torques.items():
        rel = np.abs(tau[1:]) / limits[c] - 1.0
        k, j = np.unravel_index(int(np.argmax(rel)), rel.shape)
        if rel[k, j] > worst[0]:
            worst = (float(rel[k, j]), c, int(k) + 1, int(j))
    return worst


def effort_limits(arm) -> np.ndarray:
    """The arm's effort limits (N·m or N), 1e20 where none is given (0 or ∞ in a URDF)."""
    return np.where(np.isfinite(arm.effort_limit) & (arm.effort_limit > 0), arm.effort_limit, 1e20)


def distribute(system: System, nominal, phase: int) -> Distribution:
    """The per-sample QP (module docstring) on the output samples of motion phase ``phase``.

    Parameters
    ----------
    system : System
    nominal : Nominal
        The starting nominal with the arms' joint columns (``ocp.pipeline.add_joints``): its node
        motion and arm motion enter the object's equation and the torques.
    phase : int
        Index of a ``forces: distributed`` phase.

    Raises
    ------
    SolveError
        A sample whose QP has no solution (the squeeze and torque bounds exclude each other),
        naming the time.
    """
    problem = PhaseQP(system, nominal, phase)
    N, ph, opts = len(problem.t), system.phases[phase], system.distribution
    qp = _WarmQP(problem.nx, len(problem.labels))
    X, z_all, iters = np.empty((N, problem.nx)), np.empty((N, len(problem.labels))), np.empty(N, int)
    tic = time.perf_counter()
    for k in range(N):
        s = problem.sample(k)
        sol = qp.solve(s.H, s.g, s.C, s.lo, s.hi)
        if not isinstance(sol, tuple):
            why = (f"the squeeze bound {opts.min_squeeze:g} N and the arms' torque limits exclude each other"
                   + ("" if sol == proxqp.PROXQP_PRIMAL_INFEASIBLE else f" (proxsuite: {sol.name}; an infeasible QP "
                                                                       "can also end this way)"))
            raise SolveError(f"phases[{phase}] ({ph.name!r}): load distribution has no solution at "
                             f"t = {problem.t[k]:.6g} s: {why}")
        X[k], z_all[k], iters[k] = sol
    return problem.result(X, z_all, iters, time.perf_counter() - tic)
