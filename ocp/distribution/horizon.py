"""Load distribution, second stage: the torque limits met by the written nominal's own torques.

The per-sample QP of :mod:`ocp.distribution.qp` takes the arms' motion as given.  The written
nominal's motion is the book's with the chosen forces: a massless contact node sits where its
connection carries the contact's wrench, so the nodes, and the arms holding them, move with the
forces, and their accelerations carry the forces' second derivative through the compliance.  Where
a torque limit binds, the forces bend where it engages and releases, and the inertial torque of
that acceleration takes a torque from its limit past it.  Feeding the written motion back into the
per-sample QP does not converge: sample k's inertial term depends on the forces at its neighbours
through the force spline's second derivative (of order 1/dt²), which a per-sample QP cannot see.

This stage solves the phase's QP over all its samples at once, the forces x_k = x*_k + Σ_j B_j(t_k) c_j
a quintic B-spline deviation from the squeeze (:mod:`ocp.distribution.smoothing`: smooth in time
where a bound engages or releases, and at rest at the end), the torque rows linearized on the
current written nominal, and runs the book (with the arms' IK and torques) again after each QP
(a chord iteration: the sensitivities are those of the first written nominal)::

    τ_c,k(x) ≈ τ_c,k(x_p) + B_c,k A_c,k (x_k − x_p,k) + E_c,k D_c,k Σ_j S[k, j] A_c,j (x_j − x_p,j)

B = Jᵀ and A_c (F_c = a_c + A_c x) as in the per-sample QP; D_c,k = (∂F_e,c/∂Y_c)⁻¹ the contact
node's compliance (the elastic model's Jacobian); E_c,k = ∂τ/∂Ÿ_c through the inverse kinematics
(258) and RNEA, exact by differences (q̈ and τ are linear in Ÿ at given q, q̇); S the force
spline's second-derivative operator on the samples, kept to |k − j| ≤ ``BAND`` (a cubic spline's
influence decays as 0.27^|k − j|).  The objective and the squeeze rows are the per-sample QP's;
the torque rows of the joints within 20 % of their limit enter, the phase's first sample excepted
(it is the end of gripping, whose forces are prescribed).  The iteration stops when the written
torques are within their limits to ``tol`` relative.

The iteration converges linearly, by a large factor per pass on the pan-limited showcase (3
passes on its 0.05 s grid, 6 on a 0.02 s grid; ``tests/distribution/test_distribution.py``), so
``passes`` only caps it; it makes at least one pass (the per-sample QP's forces, not smooth where
a bound binds, are kept only with ``passes=0``).  ``Distribution.stage`` records the passes and
the seconds of each for summary.json.  Should an iteration not
get there (the linear model misjudging the inertial torque that the forces' sample-to-sample
curvature buys at 1/dt²), the stage stops once the excess has grown twice in a row, keeps its
best whole-horizon iterate and records the excess left
(``Distribution.residual``).
"""
from __future__ import annotations

import dataclasses
import time

import casadi as ca
import numpy as np
import scipy.sparse as sp
from proxsuite import proxqp
from scipy.interpolate import CubicSpline

from ocp.arms import limited_inverse_kinematics
from ocp.arms.model import batch
from ocp.distribution.qp import Distribution, PhaseQP, effort_limits, worst_excess
from ocp.distribution.schedule import end_conditions, follower_forces
from ocp.distribution.smoothing import TimeBasis, at_rest, time_basis
from ocp.errors import SolveError
from ocp.model.task import Task

__all__ = ["BAND", "meet_torque_limits", "torque_excess"]

BAND = 12      # samples either side kept of the spline's second-derivative operator
NEAR = 0.8     # torque rows of joints above this fraction of their limit enter the QP


def _written_torques(problem: PhaseQP, nominal) -> dict:
    return {c: np.column_stack([nominal.columns[f"tau.{c}.{j}"][problem.idx] for j in arm.joint_names])
            for c, (arm, _, _) in problem.arms.items()}


def torque_excess(problem: PhaseQP, torques: dict) -> float:
    """Largest (|τ| − limit)/limit over the phase's samples after its first, every arm and joint."""
    return worst_excess(torques, {c: effort_limits(arm) for c, (arm, _, _) in problem.arms.items()})[0]


class _Sensitivity:
    """D_c,k and E_c,k (module docstring) on one written nominal, E computed per arm on demand."""

    def __init__(self, task: Task, nominal, problem: PhaseQP):
        model = task.model
        self.system, self.model, self.nominal, self.problem = task.system, model, nominal, problem
        Y = ca.SX.sym("Y", model.size)
        P, Ps = ca.SX.sym("P", model.n), ca.SX.sym("Ps", model.n)
        stiffness = ca.Function("elastic_jacobian", [Y, P, Ps], [ca.jacobian(model.elastic(Y, P, Ps), Y)])
        P_k, Ps_k, _ = task.reference_on(problem.t)
        K = np.asarray(stiffness.map(len(problem.t))(problem.Y.T, P_k.T, Ps_k.T)).T.reshape(
            len(problem.t), model.size, model.size).transpose(0, 2, 1)
        self.D = {c: np.linalg.inv(K[:, model.slice(c), model.slice(c)]) for c in self.system.contacts}
        self._E: dict = {}

    def E(self, contact: str) -> np.ndarray:
        """(N, nq, n): the arm's torques per unit node acceleration, N·m per (m/s², rad/s²)."""
        if contact not in self._E:
            arm, nom, space = self.problem.arms[contact][0], self.nominal, self.system.space.name
            Y, dY, ddY = (nom.block(b, contact) for b in ("Y", "dY", "ddY"))
            base = limited_inverse_kinematics(arm, space, nom.t, Y, dY, ddY)[0]
            idx = self.problem.idx
            q, dq = base.q[idx], base.dq[idx]
            (tau0,) = batch(arm.rnea, q, dq, base.ddq[idx])
            out = np.empty((len(idx), arm.nq, self.model.n))
            for i in range(self.model.n):
                shifted = ddY.copy()
                shifted[:, i] += 1.0  # q̈ is linear in Ÿ: a unit step is exact
                ik = limited_inverse_kinematics(arm, space, nom.t, Y, dY, shifted)[0]
                (tau,) = batch(arm.rnea, q, dq, ik.ddq[idx])
                out[:, :, i] = tau - tau0
            self._E[contact] = out
        return self._E[contact]


def _horizon_qp(problem: PhaseQP, sens: _Sensitivity, X_p: np.ndarray, S: np.ndarray, torques: dict,
                basis: TimeBasis):
    """Solve the whole phase's QP in the B-spline unknowns c of ``basis`` (x = x* + K c);
    (X (N, nx), z (N, rows), seconds)."""
    N, nx, m = len(problem.t), problem.nx, len(problem.names)
    samples = [problem.sample(k) for k in range(N)]
    H = sp.block_diag([s.H for s in samples], format="csc")
    g = np.concatenate([s.g for s in samples])
    rows, lo, hi, where = [], [], [], []   # where: (sample, row label index) of each QP row
    for k, s in enumerate(samples):
        for r in range(m):
            rows.append(sp.coo_matrix((s.C[r], (np.zeros(nx, int), k * nx + np.arange(nx))), shape=(1, N * nx)))
            lo.append(s.lo[r])
            hi.append(s.hi[r])
            where.append((k, r))
    for c, (arm, _, _) in problem.arms.items():
        near = np.flatnonzero(np.max(np.abs(torques[c][1:]), axis=0) >= NEAR * effort_limits(arm))
        if near.size == 0:
            continue
        E, D = sens.E(c), sens.D[c]
        for j in near:
            r = problem.labels.index(f"torque.{c}.{arm.joint_names[j]}")
            for k in range(1, N):
                w = E[k, j] @ D[k]  # N·m per (N or N·m) of the contact's wrench's second derivative
                coef = np.zeros(N * nx)
                coef[k * nx:(k + 1) * nx] = samples[k].C[r]
                shift = 0.0
                for i in range(max(0, k - BAND), min(N, k + BAND + 1)):
                    kij = S[k, i] * (w @ samples[i].A[c])
                    coef[i * nx:(i + 1) * nx] += kij
                    shift += kij @ X_p[i]
                rows.append(sp.csr_matrix(coef))
                lo.append(samples[k].lo[r] + shift)
                hi.append(samples[k].hi[r] + shift)
                where.append((k, r))
    C = sp.vstack(rows, format="csr")
    K, x0 = basis.K, basis.free
    Cx0 = C @ x0
    Hc, gc, Cc = (K.T @ H @ K).tocsc(), K.T @ (H @ x0 + g), (C @ K).tocsc()
    tic = time.perf_counter()
    for eps in (1e-10, 1e-9):  # 1e-9 should 1e-10 (near rounding for forces of 10² N) run out of iterations
        qp = proxqp.sparse.QP(K.shape[1], 0, C.shape[0])
        qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.max_iter = eps, 0.0, 20000
        qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
        # proxsuite's default certificate (1e-4) called the 0.004 s showcase's first pass infeasible
        # where HiGHS finds it feasible with margin and proxsuite solves it with a stricter one
        qp.settings.eps_primal_inf = qp.settings.eps_dual_inf = 1e-9
        qp.init(Hc, gc, None, None, Cc, np.array(lo) - Cx0, np.array(hi) - Cx0)
        qp.solve()
        if qp.results.info.status == proxqp.PROXQP_SOLVED:
            break
    seconds = time.perf_counter() - tic
    if qp.results.info.status != proxqp.PROXQP_SOLVED:
        return None, None, seconds
    z = np.zeros((N, len(problem.labels)))
    for (k, r), zr in zip(where, qp.results.z):
        z[k, r] = zr
    return basis.forces(qp.results.x).reshape(N, nx), z, seconds


def _basis(problem: PhaseQP, nominal, system) -> TimeBasis:
    """The phase's B-spline basis and end conditions (:mod:`ocp.distribution.smoothing`)."""
    N = len(problem.t)
    free = np.empty((N, problem.nx))
    for k in range(N):
        s = problem.sample(k)
        free[k] = np.linalg.lstsq(s.H, -s.g, rcond=None)[0]
    obj = (nominal.block(b, system.object)[problem.idx] for b in ("dY", "ddY"))
    return time_basis(problem.t, free, at_rest(*obj))


TOL = 1e-9  # relative: the written torques' allowed excess over their effort limits


def meet_torque_limits(task: Task, phase: int, dist: Distribution, solve_nominal, *, tol: float = TOL,
                       passes: int = 12):
    """The second stage (module docstring) after the per-sample QP ``dist`` of phase ``phase``.

    Parameters
    ----------
    task : Task
        The task whose force schedule holds the phase's forces as ``dist``'s
        (:func:`ocp.distribution.schedule.follower_forces`), and those of the distributed phases
        before it.
    solve_nominal : callable
        ``(task) -> nominal with joint columns``, as for :func:`ocp.distribution.distributed_forces`.

    Returns
    -------
    dist : Distribution
        The forces whose written nominal keeps its torques within the limits to ``tol``, or, if the
        iteration does not get there (it stops once the excess has grown twice in a row), the
        whole-horizon iterate with the smallest excess; ``torques`` are its written nominal's,
        ``passes`` the whole-horizon QPs behind it (0: the per-sample QP's forces, ``passes=0``),
        ``stage`` the record of the passes and the end conditions, ``rest`` those conditions, and
        ``residual["torque_excess_relative"]`` the largest (|τ| − limit)/limit left (0 inside).
    forces : dict follower -> FollowerForce
        Those forces, the phase's entry of the force schedule.

    Raises
    ------
    SolveError
        The whole-horizon QP has no solution (the squeeze bound and the torque limits exclude each
        other on the written motion).
    """
    system = task.system
    sens = S = basis = fallback = best = None
    seconds, grown, last, times = dist.seconds, 0, np.inf, []
    ph = system.phases[phase]
    schedule = dict(task.schedule or {})
    tic = time.perf_counter()
    for p in range(passes + 1):
        nominal = solve_nominal(task)
        problem = PhaseQP(system, nominal, phase)
        written = _written_torques(problem, nominal)
        excess = torque_excess(problem, written)
        if p == 0:  # the per-sample QP's forces: kept only should no whole-horizon pass be made
            fallback = (excess, 0, dist, task.phases[phase].forces, written)
            if passes == 0:
                break
        else:
            times.append(time.perf_counter() - tic)  # one pass: its QP and the book on its forces
            if best is None or excess < best[0]:
                best = (excess, p, dist, task.phases[phase].forces, written)
            grown = grown + 1 if excess > last else 0
            last = excess
            if excess <= tol or grown >= 2 or p == passes:
                break
        tic = time.perf_counter()
        if sens is None:
            sens = _Sensitivity(task, nominal, problem)
            basis = _basis(problem, nominal, system)
            N = len(problem.t)
            S = CubicSpline(problem.t, np.eye(N), bc_type=end_conditions(basis.rest, (N,)))(problem.t, 2)
        X_p = np.hstack([nominal.block("F", f)[problem.idx] for f in system.followers])
        X, z, sec = _horizon_qp(problem, sens, X_p, S, written, basis)
        seconds += sec
        if X is None:
            raise SolveError(f"phases[{phase}] ({ph.name!r}): load distribution: the squeeze bound and the torque "
                             f"limits exclude each other on the written motion (whole-horizon QP, pass {p + 1})")
        dist = dataclasses.replace(problem.result(X, z, np.zeros(len(problem.t), int), seconds), rest=basis.rest)
        schedule[phase] = follower_forces(system, phase, dist)
        task = task.with_forces(dict(schedule))
    excess, p, dist, forces, written = best or fallback
    stage = ({"passes": p, "passes_made": len(times), "pass_seconds": times, **basis.record()}
             if basis is not None else {})
    return dataclasses.replace(dist, torques=written, seconds=seconds, passes=p, stage=stage,
                               residual={**dist.residual, "torque_excess_relative": max(excess, 0.0)}), forces
