"""The task's phases written for :mod:`ocp.methods.collocation.transcription`: path rows and statics.

Unknown nodes, their differential orders, the reference of the unloaded state, the follower
forces and Newton's law all come from the :class:`~ocp.model.task.Task`; this module lays them out
in ``p`` (:mod:`.layout`) and writes, per phase, the path Function

    path(t, p, dp, ddp, dddp) -> (eq, ineq, cost)

with ``eq``: Newton's law of every follower and of the object (the object-MC constraint (241),
or (243) with damping) and the kinematics ``dY/dt = V``, the prescribed forces' copy, the C
block's rows and the arms' closure; ``ineq``: force bounds and joint limits; ``cost``: the
objective's density (:mod:`.objectives`).  The leader's force follows from its own row, so it
is an expression, not a variable.  The start is the equilibrium at ``t_start`` with the unknown
nodes at rest.
"""
from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.core.maps import evaluate
from ocp.model.task import Task
from ocp.methods.collocation import guess as initial_guess
from ocp.methods.collocation import optimal, pinned, signals
from ocp.methods.collocation.layout import Layout, free_phases
from ocp.methods.collocation.objectives import PathPoint, objective_for
from ocp.spec.options import CollocationSpec
from ocp.methods.collocation.transcription import DAEProblem, PhaseDAE


class ElasticDAE:
    """Builds the :class:`DAEProblem` of a task (plus the pieces the output needs).

    Parameters
    ----------
    task : Task
        The system's task (its follower-force schedule included); in optimal mode the follower
        forces of the phases :func:`~.layout.free_phases` names become unknowns (a task of the
        same system with those phases free).
    opts : CollocationSpec
        The validated options the NLP is built with.
    start_nominal : Nominal, optional
        A nominal of the same system with joint columns (the book's): the initial guess
        interpolates it (:func:`~ocp.methods.collocation.guess.from_nominal`) instead of carrying
        the start equilibrium (:func:`~ocp.methods.collocation.guess.guess`).
    """

    def __init__(self, task: Task, opts: CollocationSpec, start_nominal=None):
        system = task.system
        self.start_nominal = start_nominal  # a nominal of the same system the guess interpolates (guess: book)
        self.system, self.model, self.opts = system, task.model, opts
        free = free_phases(system, opts)
        if [ph.source == "free" for ph in task.phases] != free:
            task = Task(system, free, forces=task.schedule)
        self.task = task
        self.L = Layout(self.task, opts)
        # the system's parameters (None: a system of numbers); ``th`` the symbol the paths take
        self.theta = system.theta if system.theta is not None and len(system.theta) else None
        self.th = self.theta.symbol if self.theta is not None else ca.SX.sym("theta", 0)
        self._kw = {"theta": self.th} if self.theta is not None else {}

    # ------------------------------------------------------------------ prescribed signals
    def signal_parts(self, i: int) -> tuple[tuple[str, int], ...]:
        """(name, size) of the pieces of phase ``i``'s signal vector ``s`` (:mod:`ocp.methods.collocation.signals`):
        known functions of time, so the NLP gets them as numbers at its collocation points
        (:meth:`signals_on`), not as expressions of ``t``."""
        return signals.parts(self, i)

    def n_signals(self, i: int) -> int:
        return sum(k for _, k in self.signal_parts(i))

    def signal_function(self, i: int) -> ca.Function:
        """``signals(t, theta) -> s`` of phase ``i`` in the model's parameters (one time)."""
        def make():
            t, th = ca.SX.sym("t"), self.th
            s = ca.vertcat(*signals.rows(self, i, lambda sig, r: sig.parametric(t, r, th),
                                         self.task.reference_parametric(i, t, th)[1]))
            return ca.Function(f"signals_{i}", [t, th], [s, ca.jacobian(s, th)], ["t", "theta"], ["s", "ds"])

        return caches.kept_on(self, "signal_functions", i, make)

    def _moves_signals(self, theta) -> bool:
        """``theta`` differs from the spec's numbers in a leaf that enters a signal."""
        if self.theta is None or theta is None:
            return False
        kinds = np.array([p.kind == "signal" for p in self.theta.items])
        return bool(np.any(kinds & (np.asarray(theta, float).ravel() != self.theta.values)))

    def signal_jacobian_on(self, i: int, t, theta=None) -> np.ndarray:
        """∂s/∂theta of phase ``i`` at times ``t`` (s): shape (n_signals, len(t), len(theta))."""
        t = np.atleast_1d(np.asarray(t, float))
        k = 0 if self.theta is None else len(self.theta)
        if not k or not any(p.kind == "signal" for p in self.theta.items):
            return np.zeros((self.n_signals(i), t.size, k))
        theta = self.theta.values if theta is None else np.asarray(theta, float)
        ds = evaluate(self.signal_function(i), t.size, t[None, :], theta)[1]  # (n_s, M·k)
        return ds.reshape(self.n_signals(i), t.size, k)  # the map puts the k columns of each time side by side

    def signals_on(self, i: int, t, theta=None) -> np.ndarray:
        """Phase ``i``'s signal vectors at times ``t`` (s): shape (n_signals, len(t)); at the spec's
        numbers, or at the parameters ``theta`` (values)."""
        t = np.atleast_1d(np.asarray(t, float))
        if self._moves_signals(theta):
            return evaluate(self.signal_function(i), t.size, t[None, :], np.asarray(theta, float))[0]
        Ps = np.repeat(np.asarray(self.task.phases[i].reference, float)[:, None], t.size, axis=1)
        return np.vstack(signals.rows(self, i, lambda sig, r: sig.evaluate(t, r).T, Ps))

    def _signals(self, i: int, s) -> dict:
        out, k = {}, 0
        for name, size in self.signal_parts(i):
            out[name] = s[k:k + size]
            k += size
        return out

    # ------------------------------------------------------------------ nodes from p
    def stacked(self, i, s, p, dp, ddp, rest: bool = False):
        """Y, dY, ddY (stacked, internal order) of phase ``i`` from its signals ``s``, p and p's rates."""
        L, m = self.L, self.model
        sig = self._signals(i, s)
        pres = m.slice(L.prescribed)
        o2 = np.flatnonzero(L.order == 2)
        dYu = ca.SX(p[L.sY]) * 0 if rest else ca.vertcat(*[p[L.sV][list(o2).index(k)] if L.order[k] == 2 else dp[k]
                                                            for k in range(L.n_u)])
        ddYu = ca.SX(p[L.sY]) * 0 if rest else ca.vertcat(*[dp[L.sV][list(o2).index(k)] if L.order[k] == 2 else ddp[k]
                                                             for k in range(L.n_u)])
        Y, dY, ddY = (ca.SX.zeros(m.size) for _ in range(3))
        Y[L.y_index.tolist()], dY[L.y_index.tolist()], ddY[L.y_index.tolist()] = p[L.sY], dYu, ddYu
        Y[pres], dY[pres], ddY[pres] = sig["P"], sig["dP"], sig["ddP"]
        return Y, dY, ddY

    def object_R(self, Y):
        return self.model.object_rotation(Y[self.model.slice(self.system.object)])

    def reference(self, i: int, s):
        """(P, Ps, dP) of phase ``i``'s rigid reference from its signals (:meth:`ocp.model.task.Task.reference_at`)."""
        sig = self._signals(i, s)
        return self.task.reference_at(i, sig["P"], sig["dP"], sig["Ps"])

    # ------------------------------------------------------------------ follower forces
    def follower_forces(self, i, s, Y, p, prescribed_only: bool = False):
        """Stacked world wrenches of the followers: free (from p), coordinated (C block) or prescribed."""
        source = self.task.phases[i].source
        if source == "free" and not prescribed_only:
            return p[self.L.sF]
        if source == "coordinated":
            return self.coordinated_forces(i, s, p)
        if source == "free":
            return None
        sig = self._signals(i, s)
        W = {nm[2:]: v for nm, v in sig.items() if nm.startswith("W:")}
        return self.task.prescribed_forces_from(i, W, self.object_R(Y))

    def coordinated_forces(self, i, s, p):
        """Stage-1 follower forces of phase ``i`` from the C block and the signals ``s``."""
        ny, L = self.model.size, self.L
        sig = self._signals(i, s)
        c = p[L.sC]
        jet = ca.vertcat(*[sig[k] for k in ("P", "dP", "ddP", "d3P", "d4P")])
        return self.task.coordinated_forces_at(i, c[:ny], c[ny:], jet, sig["Ps"], **self._kw)

    def grip_copy(self, i, s, Y, p, Fs=None):
        """(every node's pose; follower forces) of phase ``i``: what the C block copies in gripping phases
        (``Fs``: the forces with the pinned coordinates' rows, :meth:`newton_rows`)."""
        return ca.vertcat(Y, self.follower_forces(i, s, Y, p) if Fs is None else Fs)

    def newton_rows(self, i, s, Y, dY, ddY, Fs, E=None):
        """(R, equations, Fs) of phase ``i``: :func:`ocp.methods.collocation.pinned.newton_rows`."""
        return pinned.newton_rows(self, i, s, Y, dY, ddY, Fs, E)

    def targets(self, i, s, k: int = 0):
        """Phase ``i``'s stacked pin targets: :func:`ocp.methods.collocation.pinned.targets`."""
        return pinned.targets(self, i, s, k)

    def force_function(self, i: int) -> ca.Function:
        """``forces(s, p) -> Fs``: the followers' world wrenches of a phase whose forces are not free."""
        def make():
            s, p = ca.SX.sym("s", self.n_signals(i)), ca.SX.sym("p", self.L.n_p)
            Y, _, _ = self.stacked(i, s, p, None, None, rest=True)
            return ca.Function(f"forces_{i}", [s, p, self.th], [self.follower_forces(i, s, Y, p)],
                               ["s", "p", "theta"], ["Fs"])

        return caches.kept_on(self, "force_functions", i, make)

    @property
    def theta_values(self) -> np.ndarray:
        """The model's parameters at the spec's numbers (empty without parameters)."""
        return self.theta.values if self.theta is not None else np.zeros(0)

    def forces_on(self, i: int, t, p) -> np.ndarray:
        """:meth:`force_function` at times ``t`` (s) for the numeric ``p`` (n_p, len(t)): (n·followers, len(t))."""
        t = np.atleast_1d(np.asarray(t, float))
        return evaluate(self.force_function(i), t.size, self.signals_on(i, t), p, self.theta_values)[0]

    def prescribed_numeric(self, i, t, p) -> np.ndarray:
        """The prescribed follower wrenches of phase ``i`` at time ``t`` (s) for the numeric ``p``."""
        def make():
            s, pp = ca.SX.sym("s", self.n_signals(i)), ca.SX.sym("p", self.L.n_p)
            Y, _, _ = self.stacked(i, s, pp, None, None, rest=True)
            return ca.Function("f", [s, pp, self.th], [self.follower_forces(i, s, Y, pp, prescribed_only=True)])

        fn = caches.kept_on(self, "prescribed_functions", i, make)
        return np.asarray(fn(self.signals_on(i, [t])[:, 0], p, self.theta_values)).ravel()

    def contact_force(self, R, Fs, name: str):
        """Contact force of ``name`` (space coordinates): the leader's own row, or the follower's ``Fs``."""
        n = self.model.n
        if name == self.system.leader:
            return R[self.model.slice(name)]
        j = self.system.followers.index(name)
        return Fs[j * n:(j + 1) * n]

    # ------------------------------------------------------------------ statics
    def statics_function(self, i: int) -> ca.Function:
        """``statics(s, p) -> eq``: equilibrium of phase ``i`` with the unknown nodes at rest (signals ``s``)."""
        L = self.L
        s, p = ca.SX.sym("s", self.n_signals(i)), ca.SX.sym("p", L.n_p)
        Y, dY, ddY = self.stacked(i, s, p, None, None, rest=True)
        Fs = self.follower_forces(i, s, Y, p)  # free phase: p's F (then fixed by the objective)
        _, rows, Fs_all = self.newton_rows(i, s, Y, dY, ddY, Fs)
        eq = [rows, p[L.sV]]
        if L.n_f and not L.free[i]:
            eq.append(p[L.sF] - self.follower_forces(i, s, Y, p, prescribed_only=True))
        if L.n_q:
            eq += [L.joints.closure(lambda nm: Y[self.model.slice(nm)], p[L.sQ]), p[L.sDQ]]  # at rest
        if L.n_c:
            eq.append(p[L.sC] - self.grip_copy(i, s, Y, p, Fs_all))
        return ca.Function(f"statics_{i}", [s, p, self.th], [ca.vertcat(*eq)], ["s", "p", "theta"], ["eq"])

    def initial_function(self) -> ca.Function:
        """``initial(t, p, s, theta) -> eq``: the statics at the start, the form :class:`DAEProblem` takes."""
        st = self.statics_function(0)
        t, p, s = ca.SX.sym("t"), ca.SX.sym("p", self.L.n_p), ca.SX.sym("s", self.n_signals(0))
        return ca.Function("initial", [t, p, s, self.th], [st(s, p, self.th)], ["t", "p", "s", "theta"], ["eq"])

    def statics_labels(self, i: int):
        L = self.L
        lab = [(f"initial_{L.family(nm)}", f"coord={c}") for nm, c in map(L.coord_label, L.eq_rows)]
        lab += [("initial_velocity", f"node={nm}, coord={c}") for nm, c in map(L.coord_label, L.y_index[L.order == 2])]
        if L.n_f and not L.free[i]:
            lab += [("initial_force", f"contact={nm}, coord={c}") for nm in self.system.followers
                    for c in self.system.coords]
        if L.n_q:
            lab += L.joints.closure_labels("initial_closure")
            lab += L.joints.rate_labels("initial_joint_velocity") if L.n_dq else []
        if L.n_c:
            lab += L.c_labels("initial_grip_state")
        return tuple(lab)

    def solve_statics(self, i: int, t: float, guess: np.ndarray) -> np.ndarray:
        """Numeric equilibrium of phase ``i`` at ``t`` (unknown Y only; V = 0, F as prescribed)."""
        L = self.L
        st = self.statics_function(i)
        y = ca.SX.sym("y", L.n_u)
        tail = np.array(guess[L.n_u:], dtype=float)  # V = 0; F, q and C as guessed (the rows below ignore q, C)
        tail[:L.n2] = 0.0
        eq = st(self.signals_on(i, [t])[:, 0], ca.vertcat(y, ca.SX(ca.DM(tail))), self.theta_values)[: len(L.eq_rows)]
        rf = ca.rootfinder("statics", "newton", ca.Function("g", [y], [eq]), {"abstol": 1e-12, "max_iter": 50})
        return np.asarray(rf(guess[L.sY])).ravel()

    @cached_property
    def grip_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(prescribed pose, unknown Y) at the end of the last gripping phase (or the start), static."""
        L = self.L
        idx = [ph.index for ph in self.task.phases if ph.kind == "gripping"]
        i = idx[-1] if idx else 0
        t = self.task.phases[i].pose.t1 if idx else self.system.t_start
        Yp = self.task.phases[i].pose.evaluate([t])[0]
        g = np.zeros(L.n_p)
        g[L.sY] = self.model.Yu[L.y_index]
        if L.n_f and not L.free[i]:
            g[L.sF] = self.prescribed_numeric(i, t, g)
        return Yp, self.solve_statics(i, t, g)

    @cached_property
    def grip_forces_object_frame(self) -> np.ndarray:
        """Follower wrenches in the object frame at the end of gripping (internal-force target)."""
        system, n, L = self.system, self.model.n, self.L
        # the spec layer guarantees one (checks_collocation: internal_force needs a prescribed grip)
        i = [ph.index for ph in self.task.phases if ph.kind == "gripping" and not L.free[ph.index]][-1]
        Yp, Ys = self.grip_state
        p = np.zeros(L.n_p)
        p[L.sY] = Ys
        Fw = self.prescribed_numeric(i, self.task.phases[i].pose.t1, p)
        Yall = np.zeros(self.model.size)
        Yall[L.y_index] = Ys
        Yall[self.model.slice(L.prescribed)] = Yp
        R0 = self.model.object_rotation(Yall[self.model.slice(system.object)])
        return np.concatenate([np.asarray(system.space.wrench_in_frame(ca.DM(R0), ca.DM(Fw[j * n:(j + 1) * n]))).ravel()
                               for j in range(len(system.followers))])

    @cached_property
    def objective(self):
        return objective_for(self)

    # ------------------------------------------------------------------ path rows
    def path_function(self, i: int) -> tuple[ca.Function, list, list, np.ndarray, np.ndarray]:
        L, ph = self.L, self.task.phases[i]
        t = ca.SX.sym("t")
        p, dp, ddp, dddp = (ca.SX.sym(nm, L.n_p) for nm in ("p", "dp", "ddp", "dddp"))
        s, theta = ca.SX.sym("s", self.n_signals(i)), self.th
        Y, dY, ddY = self.stacked(i, s, p, dp, ddp)
        R, rows, Fs = self.newton_rows(i, s, Y, dY, ddY, self.follower_forces(i, s, Y, p))
        o2 = L.y_index[L.order == 2]
        eq = [rows, dp[L.sY][np.flatnonzero(L.order == 2).tolist()] - p[L.sV]]
        eq_lab = [(L.family(nm), f"coord={c}") for nm, c in map(L.coord_label, L.eq_rows)]
        eq_lab += [("kinematics", f"node={nm}, coord={c}") for nm, c in map(L.coord_label, o2)]
        if L.n_f and not L.free[i]:
            eq.append(p[L.sF] - self.follower_forces(i, s, Y, p, prescribed_only=True))
            eq_lab += [("force_prescribed", f"contact={nm}, coord={c}") for nm in self.system.followers
                       for c in self.system.coords]
        if L.n_c:
            if ph.kind == "gripping":
                eq.append(p[L.sC] - self.grip_copy(i, s, Y, p, Fs))
                eq_lab += L.c_labels("grip_state")
            else:
                eq.append(dp[L.sC])
                eq_lab += L.c_labels("grip_hold")
        tau = None
        if L.n_q:
            J = L.joints
            q, dq, ddq = L.joint_motion(p, dp, ddp)
            eq += [J.closure(lambda nm: Y[self.model.slice(nm)], q)] + ([dp[L.sQ] - dq] if L.n_dq else [])
            eq_lab += J.closure_labels() + (J.rate_labels() if L.n_dq else [])
            tau = J.torques(q, dq, ddq, lambda nm: self.contact_force(R, Fs, nm))
        ineq, lab, lo, hi = self._force_bounds(i, R, Fs, Y)
        if L.n_q:
            rows, jlab, jlo, jhi = L.joints.inequalities(q, dq, tau, ("torque",) if L.n_dq else
                                                         ("position", "velocity", "torque"))
            ineq += rows
            lab += jlab
            lo += jlo
            hi += jhi
        cost = self.objective.density(PathPoint(t, p, dp, ddp, dddp, Y, Fs, self.object_R(Y), tau,
                                                p[L.sQ] if L.n_q else None))
        fn = ca.Function(f"path_{ph.name}", [t, p, dp, ddp, dddp, s, theta],
                         [ca.vertcat(*eq), ca.vertcat(*ineq) if ineq else ca.SX(0, 1), cost],
                         ["t", "p", "dp", "ddp", "dddp", "s", "theta"], ["eq", "ineq", "cost"])
        return fn, eq_lab, lab, np.asarray(lo, float), np.asarray(hi, float)

    def _force_bounds(self, i, R, Fs, Y):
        """Contact-force bound rows of phase ``i`` (the leader's force is its own row's balance)."""
        system, n = self.system, self.model.n
        Fall = ca.vertcat(R[self.model.slice(system.leader)], Fs)
        R0 = self.object_R(Y)
        ineq, lab, lo, hi = [], [], [], []
        for b in self.opts.bounds:
            if b.phases and system.phases[i].name not in b.phases:
                continue
            j = ([system.leader, *system.followers]).index(b.contact)
            wf = Fall[j * n:(j + 1) * n]
            if b.frame == "object":
                wf = system.space.wrench_in_frame(R0, wf)
            ineq.append(wf[system.coords.index(b.coord)])
            lab.append(("force_bound", f"contact={b.contact}, coord={b.coord}, frame={b.frame}"))
            lo.append(-np.inf if b.lower is None else b.lower)
            hi.append(np.inf if b.upper is None else b.upper)
        return ineq, lab, lo, hi

    # ------------------------------------------------------------------ problem
    def guess(self, t: np.ndarray) -> np.ndarray:
        """:func:`ocp.methods.collocation.guess.from_nominal` of :attr:`start_nominal` when there is one, else
        :func:`ocp.methods.collocation.guess.guess`."""
        if self.start_nominal is not None:
            return initial_guess.from_nominal(self, self.start_nominal, t)
        return initial_guess.guess(self, t)

    def problem(self, intervals: list[int], edges: list[np.ndarray] | None = None) -> DAEProblem:
        """The DAE problem on ``intervals`` uniform intervals per phase, or on the phases' mesh
        ``edges`` (s; then ``intervals`` is their count)."""
        phases = []
        for ph in self.system.phases:
            i = ph.index
            fn, eq_lab, in_lab, lo, hi = self.path_function(i)
            phases.append(PhaseDAE(ph.name, ph.t0, ph.t1, intervals[i], fn, tuple(eq_lab), tuple(in_lab), lo, hi,
                                   signals=self._signal_source(i), signal_jacobian=self._signal_source(i, True),
                                   edges=None if edges is None else edges[i]))
        theta = self.theta_values
        lb, ub = optimal.variable_bounds(self)
        final, final_labels = optimal.final_function(self) if optimal.rests_at_end(self) else (None, ())
        return DAEProblem(self.L.p_labels, tuple(phases), self.initial_function(), self.statics_labels(0),
                          final=final, final_labels=final_labels,
                          guess=self.guess, p_lb=lb, p_ub=ub, initial_signals=self._signal_source(0),
                          initial_signal_jacobian=self._signal_source(0, True), theta=theta)

    def _signal_source(self, i: int, jacobian: bool = False):
        def signals(t, theta=None):
            return self.signal_jacobian_on(i, t, theta) if jacobian else self.signals_on(i, t, theta)
        return signals
