"""The nominal-synthesis DAE of a spec, written for :mod:`ocp.collocation.transcription`.

Unknown nodes: the contacts (object conditions) or the followers and the object (leader
conditions).  Equations: Newton's law of every follower and of the object (the object-MC
constraint (241), or (243) with damping), at every collocation point, with the prescribed pose
and follower forces entering as functions of time.  The leader's force follows from its own
row, so it is an expression, not a variable.

Polynomials ``p = (Y, V, F)``:
- ``Y``: every unknown coordinate.  Its order is fixed by the equations: second order when the
  node is massive and its row is an equation (then ``V`` is its velocity, ``dY/dt = V``), first
  order when damping couples it into an equation (only if ``spec.damping``), algebraic
  otherwise (no fake masses: an algebraic coordinate is a polynomial pinned at collocation
  points; with Radau its continuity is consistent because τ_d = 1).
- ``F``: free follower forces (optimal mode only), world frame, continuous in time.
- ``q``: the arms' joint positions (``joint_space: true``; algebraic, tied to the contact nodes
  by the closure (258), see :mod:`.joints`).
- ``C``: the end-of-gripping follower poses and forces (feasibility mode with ``forces:
  coordinated``): equal to the followers' state during gripping phases, constant (dC/dt = 0)
  in motion phases, so a coordinated phase's forces (Stage 1, (237), (238), (244)) are
  functions of the NLP's end-of-gripping state, stage by stage (fatrop's structure holds).

The start is the equilibrium at ``t_start`` with the unknown nodes at rest.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..elastic import ElasticModel, rotate_wrench
from ..errors import ModelError, SpecError
from ..rotations import matrix_to_rotvec, planar_matrix, rotvec_to_matrix
from ..spec import POSITION_DIM, Spec
from ..book.formulation import reference_rotation, transport as rigid_transport
from ..trajectory import force_signals, pose_signals
from .joints import JointSpace
from .options import CollocationSpec
from .transcription import DAEProblem, PhaseDAE


@dataclass
class Layout:
    """Where each physical unknown sits in ``p`` and in the stacked node vector."""

    spec: Spec
    model: ElasticModel
    opts: CollocationSpec

    # ------------------------------------------------------------------ nodes
    @cached_property
    def prescribed(self) -> str:
        return self.spec.object.name if self.spec.conditions == "object" else self.spec.leader

    @cached_property
    def unknown(self) -> tuple[str, ...]:
        return tuple(nm for nm in self.model.names if nm != self.prescribed)

    @cached_property
    def eq_nodes(self) -> tuple[str, ...]:
        return tuple(nm for nm in self.model.names if nm != self.spec.leader)

    def rows(self, names) -> np.ndarray:
        return np.concatenate([np.arange(self.model.slice(nm).start, self.model.slice(nm).stop) for nm in names])

    @cached_property
    def y_index(self) -> np.ndarray:
        return self.rows(self.unknown)

    @cached_property
    def eq_rows(self) -> np.ndarray:
        return self.rows(self.eq_nodes)

    @cached_property
    def order(self) -> np.ndarray:
        """0 (algebraic), 1 or 2 per unknown coordinate."""
        m, n = self.model, self.model.n
        Y, dnu = ca.SX.sym("Y", m.size), ca.SX.sym("dnu", m.size)
        W = np.asarray(ca.Function("W", [Y], [ca.jacobian(m.inertial(Y, ca.DM.zeros(m.size), dnu), dnu)])(m.Yu))
        D = m.D if self.spec.damping else np.zeros_like(m.D)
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

    # ------------------------------------------------------------------ p layout
    @property
    def n_u(self) -> int:
        return len(self.y_index)

    @property
    def n2(self) -> int:
        return int(np.sum(self.order == 2))

    @cached_property
    def free(self) -> list[bool]:
        """Per phase: are the follower forces free (optimal mode) ?"""
        forces = force_signals(self.spec)
        if self.opts.mode == "feasibility":
            return [False] * len(forces)  # 'coordinated' phases: functions of the C block
        names = [ph.name for ph in self.spec.phases]
        if self.opts.free_phases is not None:
            bad = [p for p in self.opts.free_phases if p not in names]
            if bad:
                raise SpecError("collocation.free_phases", f"unknown phases {bad}; expected names from {names}")
            return [ph.name in self.opts.free_phases or f == "coordinated" for ph, f in zip(self.spec.phases, forces)]
        return [ph.kind == "motion" or f == "coordinated" for ph, f in zip(self.spec.phases, forces)]

    @property
    def n_f(self) -> int:
        return self.model.n * len(self.spec.followers) if any(self.free) else 0

    @cached_property
    def coordinated(self) -> list[bool]:
        """Per phase: 'coordinated' forces computed from the C block (feasibility mode)."""
        forces = force_signals(self.spec)
        out = [f == "coordinated" and not fr for f, fr in zip(forces, self.free)]
        for i, (ph, c) in enumerate(zip(self.spec.phases, out)):
            if c and not any(p.kind == "gripping" for p in self.spec.phases[:i]):
                raise ModelError(f"phase {ph.name!r} has coordinated forces but no gripping phase precedes it "
                                 "(Stage 1 carries the end-of-gripping state)")
        return out

    @property
    def n_c(self) -> int:
        return 2 * self.model.n * len(self.spec.followers) if any(self.coordinated) else 0

    @cached_property
    def joints(self) -> JointSpace | None:
        return JointSpace(self.spec, self.opts) if self.opts.joint_space else None

    @property
    def n_q(self) -> int:
        return self.joints.n_q if self.joints is not None else 0

    @property
    def n_p(self) -> int:
        return self.n_u + self.n2 + self.n_f + self.n_q + self.n_c

    @property
    def sY(self) -> slice:
        return slice(0, self.n_u)

    @property
    def sV(self) -> slice:
        return slice(self.n_u, self.n_u + self.n2)

    @property
    def sF(self) -> slice:
        return slice(self.n_u + self.n2, self.n_u + self.n2 + self.n_f)

    @property
    def sQ(self) -> slice:
        return slice(self.sF.stop, self.sF.stop + self.n_q)

    @property
    def sC(self) -> slice:
        return slice(self.sQ.stop, self.n_p)

    def coord_label(self, gi: int) -> tuple[str, str]:
        n = self.model.n
        return self.model.names[gi // n], self.spec.coords[gi % n]

    @cached_property
    def p_labels(self) -> tuple[str, ...]:
        lab = [f"Y.{nm}.{c}" for nm, c in map(self.coord_label, self.y_index)]
        lab += [f"V.{nm}.{c}" for nm, c in map(self.coord_label, self.y_index[self.order == 2])]
        if self.n_f:
            lab += [f"F.{nm}.{c}" for nm in self.spec.followers for c in self.spec.coords]
        if self.n_q:
            lab += list(self.joints.labels)
        if self.n_c:
            lab += [f"C.{k}.{nm}.{c}" for k in ("Y", "F") for nm in self.spec.followers for c in self.spec.coords]
        return tuple(lab)

    def c_labels(self, family: str):
        return [(family, f"node={nm}, coord={c}, of={k}") for k in ("Y", "F") for nm in self.spec.followers
                for c in self.spec.coords]

    def family(self, node: str) -> str:
        return "object_mc" if node == self.spec.object.name else f"contact_{node}"


# ---------------------------------------------------------------------- the phase equations

class ElasticDAE:
    """Builds the :class:`DAEProblem` of a spec (plus the pieces the output needs)."""

    def __init__(self, spec: Spec, model: ElasticModel, opts: CollocationSpec):
        self.spec, self.model, self.opts = spec, model, opts
        self.L = Layout(spec, model, opts)
        self.poses = pose_signals(spec)
        self.forces = force_signals(spec)
        self._check_bounds()
        self.references = self._references()

    # ------------------------------------------------------------------ helpers
    def _check_bounds(self):
        names = [ph.name for ph in self.spec.phases]
        for i, b in enumerate(self.opts.bounds):
            where = f"collocation.bounds[{i}]"
            if b.contact not in self.spec.contact_names:
                raise SpecError(f"{where}.contact", f"expected one of {self.spec.contact_names}, got {b.contact!r}")
            if b.coord not in self.spec.coords:
                raise SpecError(f"{where}.coord", f"expected one of {self.spec.coords} ({self.spec.space}), got {b.coord!r}")
            if b.phases and any(p not in names for p in b.phases):
                raise SpecError(f"{where}.phases", f"expected phase names from {names}, got {b.phases}")
        if self.opts.objective.effort > 0 and not self.opts.joint_space:
            raise ModelError("collocation.objective.effort: the torques are NLP expressions only with "
                             "collocation.joint_space: true")

    def _references(self) -> list[tuple[np.ndarray, bool]]:
        """Per phase: (Ps, moving): the matrix-K reference pose at the end of gripping."""
        ref = self.poses[0].evaluate([self.spec.t_start])[0]
        out = []
        for ph, sig in zip(self.spec.phases, self.poses):
            if ph.kind == "gripping":
                ref = sig.evaluate([sig.t1])[0]
            out.append((ref.copy(), ph.kind == "motion"))
        return out

    def stacked(self, t, i, p, dp, ddp, rest: bool = False):
        """Y, dY, ddY (stacked, internal order) of phase ``i`` at time ``t`` from p and its rates."""
        L, m = self.L, self.model
        sig = self.poses[i]
        Yp, dYp, ddYp = (sig.symbolic(t, r) for r in range(3))
        pres = m.slice(L.prescribed)
        o2 = np.flatnonzero(L.order == 2)
        dYu = ca.SX(p[L.sY]) * 0 if rest else ca.vertcat(*[p[L.sV][list(o2).index(k)] if L.order[k] == 2 else dp[k]
                                                            for k in range(L.n_u)])
        ddYu = ca.SX(p[L.sY]) * 0 if rest else ca.vertcat(*[dp[L.sV][list(o2).index(k)] if L.order[k] == 2 else ddp[k]
                                                             for k in range(L.n_u)])
        Y, dY, ddY = (ca.SX.zeros(m.size) for _ in range(3))
        Y[L.y_index.tolist()], dY[L.y_index.tolist()], ddY[L.y_index.tolist()] = p[L.sY], dYu, ddYu
        Y[pres], dY[pres], ddY[pres] = Yp, dYp, ddYp
        return Y, dY, ddY

    def reference(self, t, i):
        Ps, moving = self.references[i]
        if moving:
            return self.poses[i].symbolic(t, 0), ca.DM(Ps), self.poses[i].symbolic(t, 1)
        return ca.DM(Ps), ca.DM(Ps), ca.DM.zeros(self.model.n)

    def object_R(self, Y):
        return self.model.object_rotation(Y[self.model.slice(self.spec.object.name)])

    def follower_forces(self, t, i, Y, p, prescribed_only: bool = False):
        """Stacked world wrenches of the followers (prescribed, or free from p)."""
        spec, n = self.spec, self.model.n
        if self.L.free[i] and not prescribed_only:
            return p[self.L.sF]
        f = self.forces[i]
        if f == "coordinated":
            return self.coordinated_forces(t, i, p) if self.L.coordinated[i] else None
        parts = []
        for nm in spec.followers:
            if nm not in f:
                parts.append(ca.SX.zeros(n))
                continue
            w = f[nm].signal.symbolic(t, 0)
            parts.append(rotate_wrench(spec.space, self.object_R(Y), w) if f[nm].frame == "object" else w)
        return ca.vertcat(*parts)

    def coordinated_forces(self, t, i, p):
        """Stage-1 follower forces of phase ``i`` (5.4.3 Steps 4–9) from the C block: the end-of-gripping
        follower pose carried rigidly with the prescribed node (237), its elastic force rotated (238),
        gravity kept (the (I − A_rᵀ) G correction) and the rigid motion's inertial force (244) added.
        ``t`` must be a pure symbol (the rigid motion is differentiated in it)."""
        spec, m, n, L = self.spec, self.model, self.model.n, self.L
        space, ref = spec.space, ca.DM(self.references[i][0])
        P = self.poses[i].symbolic(t, 0)
        c = p[L.sC]
        nf = len(spec.followers)
        cY, cF = c[:n * nf], c[n * nf:]
        Rr = reference_rotation(space, ref, P)
        parts = []
        for j, s in enumerate(spec.followers):
            sl = m.slice(s)
            Ys = rigid_transport(space, cY[j * n:(j + 1) * n], ref, P)
            dYs = ca.jacobian(Ys, t)
            ddYs = ca.jacobian(dYs, t)
            place = [(Ys, dYs, ddYs) if nm == s else (ca.DM(m.Yu[m.slice(nm)]), ca.DM.zeros(n), ca.DM.zeros(n))
                     for nm in m.names]
            Yf, dYf, ddYf = (ca.vertcat(*[x[k] for x in place]) for k in range(3))
            Fi = m.inertial(Yf, m.twist(Yf, dYf), m.twist_dot(Yf, dYf, ddYf))[sl]
            G = ca.DM(m.G[sl])
            parts.append(Fi + rotate_wrench(space, Rr, cF[j * n:(j + 1) * n] + G) - G)
        return ca.vertcat(*parts)

    def grip_copy(self, t, i, Y, p):
        """(follower poses; follower forces) of phase ``i``: what the C block copies in gripping phases."""
        Ys = ca.vertcat(*[Y[self.model.slice(s)] for s in self.spec.followers])
        return ca.vertcat(Ys, self.follower_forces(t, i, Y, p))

    def force_function(self, i: int) -> ca.Function:
        """``forces(t, p) -> Fs``: the followers' world wrenches of a phase whose forces are not free."""
        cache = self.__dict__.setdefault("_force_functions", {})
        if i not in cache:
            L = self.L
            t, p = ca.SX.sym("t"), ca.SX.sym("p", L.n_p)
            Y, _, _ = self.stacked(t, i, p, None, None, rest=True)
            cache[i] = ca.Function(f"forces_{i}", [t, p], [self.follower_forces(t, i, Y, p)], ["t", "p"], ["Fs"])
        return cache[i]

    def contact_force(self, R, Fs, name: str):
        """Contact force of ``name`` (space coordinates): the leader's own row, or the follower's ``Fs``."""
        n = self.model.n
        if name == self.spec.leader:
            return R[self.model.slice(name)]
        j = self.spec.followers.index(name)
        return Fs[j * n:(j + 1) * n]

    def balance(self, Y, dY, ddY, Fs, P, Ps, dP):
        """Newton's law of every node with the leader's force left out: R (stacked)."""
        m, n = self.model, self.model.n
        nu, dnu = m.twist(Y, dY), m.twist_dot(Y, dY, ddY)
        R = m.inertial(Y, nu, dnu) + m.elastic(Y, P, Ps) - m.G
        if self.spec.damping:
            R = R + m.damping(Y, nu, P, Ps, dP)
        Fc = ca.vertcat(ca.SX.zeros(n), Fs)
        return R - ca.vertcat(Fc, ca.SX.zeros(n))

    # ------------------------------------------------------------------ coordination target
    def transport(self, Yp, Yps, Ys):
        """The unknown nodes' poses ``Ys`` (end of gripping) moved rigidly with the prescribed node."""
        L, space, n = self.L, self.spec.space, self.model.n
        dim = POSITION_DIM[space]
        out = []
        for j, nm in enumerate(L.unknown):
            y = Ys[j * n:(j + 1) * n]
            if space == "line":
                out.append(y + Yp - Yps)
            elif space == "planar":
                Rr = planar_matrix(Yp[2] - Yps[2])
                out.append(ca.vertcat(Yp[:2] + Rr @ (y[:2] - Yps[:2]), y[2] + Yp[2] - Yps[2]))
            else:
                Rr = rotvec_to_matrix(Yp[3:]) @ rotvec_to_matrix(Yps[3:]).T
                out.append(ca.vertcat(Yp[:dim] + Rr @ (y[:dim] - Yps[:dim]), matrix_to_rotvec(Rr @ rotvec_to_matrix(y[3:]))))
        return ca.vertcat(*out)

    def deviation(self, Y, target):
        if self.spec.space != "spatial":
            return Y - target
        n, parts = self.model.n, []
        for j in range(len(self.L.unknown)):
            a, b = Y[j * n:(j + 1) * n], target[j * n:(j + 1) * n]
            parts += [a[:3] - b[:3], matrix_to_rotvec(rotvec_to_matrix(b[3:]).T @ rotvec_to_matrix(a[3:]))]
        return ca.vertcat(*parts)

    # ------------------------------------------------------------------ statics
    def statics_function(self, i: int) -> ca.Function:
        """``statics(t, p) -> eq``: equilibrium of phase ``i`` with the unknown nodes at rest."""
        L = self.L
        t, p = ca.SX.sym("t"), ca.SX.sym("p", L.n_p)
        Y, dY, ddY = self.stacked(t, i, p, None, None, rest=True)
        Fs = self.follower_forces(t, i, Y, p)  # free phase: p's F (then fixed by the objective)
        R = self.balance(Y, dY, ddY, Fs, *self.reference(t, i))
        eq = [R[L.eq_rows.tolist()], p[L.sV]]
        if L.n_f and not L.free[i]:
            eq.append(p[L.sF] - self.follower_forces(t, i, Y, p, prescribed_only=True))
        if L.n_q:
            eq.append(L.joints.closure(lambda nm: Y[self.model.slice(nm)], p[L.sQ]))
        if L.n_c:
            eq.append(p[L.sC] - self.grip_copy(t, i, Y, p))
        return ca.Function(f"statics_{i}", [t, p], [ca.vertcat(*eq)], ["t", "p"], ["eq"])

    def statics_labels(self, i: int):
        L = self.L
        lab = [(f"initial_{L.family(nm)}", f"coord={c}") for nm, c in map(L.coord_label, L.eq_rows)]
        lab += [("initial_velocity", f"node={nm}, coord={c}") for nm, c in map(L.coord_label, L.y_index[L.order == 2])]
        if L.n_f and not L.free[i]:
            lab += [("initial_force", f"contact={nm}, coord={c}") for nm in self.spec.followers for c in self.spec.coords]
        if L.n_q:
            lab += L.joints.closure_labels("initial_closure")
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
        eq = st(t, ca.vertcat(y, ca.SX(ca.DM(tail))))[: len(L.eq_rows)]
        rf = ca.rootfinder("statics", "newton", ca.Function("g", [y], [eq]), {"abstol": 1e-12, "max_iter": 50})
        return np.asarray(rf(guess[L.sY])).ravel()

    @cached_property
    def grip_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(prescribed pose, unknown Y) at the end of the last gripping phase (or the start), static."""
        L = self.L
        idx = [i for i, ph in enumerate(self.spec.phases) if ph.kind == "gripping"]
        i = idx[-1] if idx else 0
        t = self.poses[i].t1 if idx else self.spec.t_start
        Yp = self.poses[i].evaluate([t])[0]
        g = np.zeros(L.n_p)
        g[L.sY] = self.model.Yu[L.y_index]
        if L.n_f and not L.free[i]:
            g[L.sF] = self._prescribed_numeric(i, t, g)
        return Yp, self.solve_statics(i, t, g)

    def _prescribed_numeric(self, i, t, p):
        tt, pp = ca.SX.sym("t"), ca.SX.sym("p", self.L.n_p)
        Y, _, _ = self.stacked(tt, i, pp, None, None, rest=True)
        f = ca.Function("f", [tt, pp], [self.follower_forces(tt, i, Y, pp, prescribed_only=True)])
        return np.asarray(f(t, p)).ravel()

    # ------------------------------------------------------------------ phases
    def path_function(self, i: int) -> tuple[ca.Function, list, list, np.ndarray, np.ndarray]:
        L, spec, n, obj = self.L, self.spec, self.model.n, self.opts.objective
        t = ca.SX.sym("t")
        p, dp, ddp, dddp = (ca.SX.sym(nm, L.n_p) for nm in ("p", "dp", "ddp", "dddp"))
        Y, dY, ddY = self.stacked(t, i, p, dp, ddp)
        P, Ps, dP = self.reference(t, i)
        Fs = self.follower_forces(t, i, Y, p)
        R = self.balance(Y, dY, ddY, Fs, P, Ps, dP)
        o2 = L.y_index[L.order == 2]
        eq = [R[L.eq_rows.tolist()], dp[L.sY][np.flatnonzero(L.order == 2).tolist()] - p[L.sV]]
        eq_lab = [(L.family(nm), f"coord={c}") for nm, c in map(L.coord_label, L.eq_rows)]
        eq_lab += [("kinematics", f"node={nm}, coord={c}") for nm, c in map(L.coord_label, o2)]
        if L.n_f and not L.free[i]:
            eq.append(p[L.sF] - self.follower_forces(t, i, Y, p, prescribed_only=True))
            eq_lab += [("force_prescribed", f"contact={nm}, coord={c}") for nm in spec.followers for c in spec.coords]
        if L.n_c:
            if spec.phases[i].kind == "gripping":
                eq.append(p[L.sC] - self.grip_copy(t, i, Y, p))
                eq_lab += L.c_labels("grip_state")
            else:
                eq.append(dp[L.sC])
                eq_lab += L.c_labels("grip_hold")
        tau = None
        if L.n_q:
            J = L.joints
            eq.append(J.closure(lambda nm: Y[self.model.slice(nm)], p[L.sQ]))
            eq_lab += J.closure_labels()
            tau = J.torques(p[L.sQ], dp[L.sQ], ddp[L.sQ], lambda nm: self.contact_force(R, Fs, nm))
        # inequalities: contact-force bounds (the leader's force is its own row's balance)
        Fall = ca.vertcat(R[self.model.slice(spec.leader)], Fs)
        R0 = self.object_R(Y)
        ineq, lab, lo, hi = [], [], [], []
        for b in self.opts.bounds:
            if b.phases and spec.phases[i].name not in b.phases:
                continue
            k = spec.contact_names.index(b.contact)
            j = ([spec.leader, *spec.followers]).index(b.contact)
            wf = Fall[j * n:(j + 1) * n]
            if b.frame == "object":
                wf = rotate_wrench(spec.space, R0.T, wf)
            ineq.append(wf[spec.coords.index(b.coord)])
            lab.append(("force_bound", f"contact={spec.contact_names[k]}, coord={b.coord}, frame={b.frame}"))
            lo.append(-np.inf if b.lower is None else b.lower)
            hi.append(np.inf if b.upper is None else b.upper)
        if L.n_q:
            rows, jlab, jlo, jhi = L.joints.inequalities(p[L.sQ], dp[L.sQ], tau)
            ineq += rows
            lab += jlab
            lo += jlo
            hi += jhi
        # objective density
        cost = ca.SX(0)
        if obj.coordination:
            Yp_s, Ys = self.grip_state
            target = self.transport(Y[self.model.slice(L.prescribed)], ca.DM(Yp_s), ca.DM(Ys))
            cost += obj.coordination * ca.sumsqr(self.deviation(p[L.sY], target))
        contact_coords = [k for k in range(L.n_u) if L.coord_label(L.y_index[k])[0] != spec.object.name]
        if obj.jerk:
            o2l = list(np.flatnonzero(L.order == 2))
            jerk = ca.vertcat(*[ddp[L.sV][o2l.index(k)] if L.order[k] == 2 else dddp[k] for k in contact_coords])
            cost += obj.jerk * ca.sumsqr(jerk)
        if obj.force_rate and L.n_f:
            cost += obj.force_rate * ca.sumsqr(dp[L.sF])
        if obj.internal_force:
            w_grip = self.grip_forces_object_frame
            w_now = ca.vertcat(*[rotate_wrench(spec.space, R0.T, Fs[j * n:(j + 1) * n]) for j in range(len(spec.followers))])
            cost += obj.internal_force * ca.sumsqr(w_now - ca.DM(w_grip))
        if obj.effort:
            cost += obj.effort * ca.sumsqr(tau)
        fn = ca.Function(f"path_{spec.phases[i].name}", [t, p, dp, ddp, dddp],
                         [ca.vertcat(*eq), ca.vertcat(*ineq) if ineq else ca.SX(0, 1), cost],
                         ["t", "p", "dp", "ddp", "dddp"], ["eq", "ineq", "cost"])
        return fn, eq_lab, lab, np.asarray(lo, float), np.asarray(hi, float)

    @cached_property
    def grip_forces_object_frame(self) -> np.ndarray:
        """Follower wrenches in the object frame at the end of gripping (internal-force target)."""
        spec, n, L = self.spec, self.model.n, self.L
        idx = [i for i, ph in enumerate(spec.phases) if ph.kind == "gripping" and not L.free[i]]
        if not idx:
            raise ModelError("collocation.objective.internal_force needs a gripping phase with prescribed forces")
        i = idx[-1]
        Yp, Ys = self.grip_state
        p = np.zeros(L.n_p)
        p[L.sY] = Ys
        t = self.poses[i].t1
        Fw = self._prescribed_numeric(i, t, p)
        Yall = np.zeros(self.model.size)
        Yall[L.y_index] = Ys
        Yall[self.model.slice(L.prescribed)] = Yp
        R0 = self.model.object_rotation(Yall[self.model.slice(spec.object.name)])
        return np.concatenate([np.asarray(rotate_wrench(spec.space, ca.DM(R0).T, ca.DM(Fw[j * n:(j + 1) * n]))).ravel()
                               for j in range(len(spec.followers))])

    # ------------------------------------------------------------------ guess
    def guess(self, t: np.ndarray) -> np.ndarray:
        """Rigid transport of the start equilibrium with the prescribed node; V = 0; F as prescribed;
        q by the arms' IK of those nodes; C the followers' guessed state at the end of the latest
        gripping phase (the current one while gripping)."""
        t = np.asarray(t, dtype=float)
        L = self.L
        out = self._guess_nodes(t)
        ph_of = self._phase_index(t)
        if L.n_q:
            Yall = self._stacked_numeric(t, out, ph_of)
            out[L.sQ] = L.joints.guess({nm: Yall[:, self.model.slice(nm)] for nm in self.spec.contact_names})
        if L.n_c:
            tc = t.copy()
            for i, ph in enumerate(self.spec.phases):
                if ph.kind == "motion":
                    before = [k for k in range(i) if self.spec.phases[k].kind == "gripping"]
                    tc[ph_of == i] = self.poses[before[-1]].t1 if before else self.spec.t_start
            base = self._guess_nodes(tc)
            ph_c = self._phase_index(tc)
            Yc = self._stacked_numeric(tc, base, ph_c)
            n, nf = self.model.n, len(self.spec.followers)
            out[L.sC.start:L.sC.start + n * nf] = np.hstack([Yc[:, self.model.slice(s)] for s in self.spec.followers]).T
            for i in np.unique(ph_c):
                m = ph_c == i
                fn = self.force_function(int(i)).map(int(m.sum()))
                out[L.sC.start + n * nf:L.sC.stop, m] = np.asarray(fn(tc[m][None, :], base[:, m]))
        return out

    def _phase_index(self, t: np.ndarray) -> np.ndarray:
        bounds = [ph.t_end for ph in self.spec.phases]
        return np.minimum(np.searchsorted(bounds, t, side="left"), len(bounds) - 1)

    def _stacked_numeric(self, t: np.ndarray, p: np.ndarray, ph_of: np.ndarray) -> np.ndarray:
        """Stacked node poses (M, size) from p (n_p, M) and the prescribed pose."""
        L = self.L
        Y = np.zeros((len(t), self.model.size))
        Y[:, L.y_index] = p[L.sY].T
        pres = self.model.slice(L.prescribed)
        for i in np.unique(ph_of):
            m = ph_of == i
            Y[m, pres] = self.poses[int(i)].evaluate(t[m])
        return Y

    def _guess_nodes(self, t: np.ndarray) -> np.ndarray:
        L = self.L
        g0 = np.zeros(L.n_p)
        g0[L.sY] = self.model.Yu[L.y_index]
        if L.n_f and not L.free[0]:
            g0[L.sF] = self._prescribed_numeric(0, self.spec.t_start, g0)
        Y0 = self.solve_statics(0, self.spec.t_start, g0)
        Yp0 = self.poses[0].evaluate([self.spec.t_start])[0]
        out = np.zeros((L.n_p, len(t)))
        a, b, c = ca.SX.sym("a", self.model.n), ca.SX.sym("b", self.model.n), ca.SX.sym("c", L.n_u)
        tr = ca.Function("transport", [a, b, c], [self.transport(a, b, c)])
        bounds = [ph.t_end for ph in self.spec.phases]
        ph_of = np.minimum(np.searchsorted(bounds, t, side="left"), len(bounds) - 1)
        for i in range(len(self.spec.phases)):
            m = ph_of == i
            if not np.any(m):
                continue
            Yp = self.poses[i].evaluate(t[m])
            out[L.sY, m] = np.asarray(tr.map(int(m.sum()))(Yp.T, Yp0, Y0))
            if L.n_f:
                if not L.free[i]:
                    for q in np.flatnonzero(m):
                        pp = out[:, q].copy()
                        out[L.sF, q] = self._prescribed_numeric(i, t[q], pp)
                elif i > 0:
                    out[L.sF, m] = out[L.sF, np.flatnonzero(ph_of == i - 1)[-1]][:, None] if np.any(ph_of == i - 1) else 0.0
        return out

    # ------------------------------------------------------------------ problem
    def problem(self, intervals: list[int]) -> DAEProblem:
        phases = []
        for i, ((t0, t1), ph) in enumerate(zip(self.spec.phase_times(), self.spec.phases)):
            fn, eq_lab, in_lab, lo, hi = self.path_function(i)
            phases.append(PhaseDAE(ph.name, t0, t1, intervals[i], fn, tuple(eq_lab), tuple(in_lab), lo, hi))
        return DAEProblem(self.L.p_labels, tuple(phases), self.statics_function(0), self.statics_labels(0),
                          guess=self.guess)
