"""Direct collocation of a multi-phase DAE, independent of any physical model.

The unknowns are ``n_p`` piecewise polynomials ``p(t)`` (degree ``d`` on each mesh interval,
continuous at mesh points; phase boundaries are mesh points).  On interval ``k`` the polynomial
interpolates the mesh value ``X_k`` (τ = 0) and the collocation values ``U_k`` (τ_1..τ_d).  A
phase supplies one named CasADi ``Function``

    path(t, p, dp, ddp, dddp) -> (eq, ineq, cost)

or, with known signals and parameters, ``path(t, p, dp, ddp, dddp, s, theta)``, where ``s`` are
numbers the phase computes at each point (a prescribed pose, its rates: known functions of time)
and ``theta`` constants of the model; both are the NLP's parameter vector (:attr:`Transcription.par`,
values :meth:`Transcription.parameter_values`), so the NLP holds no expression of ``t`` for
them and a new ``theta`` needs no new graph.  The path is
evaluated at every collocation point (``eq == 0``), at the interval start and at every
collocation point (``ineq_lb <= ineq <= ineq_ub``), with ``cost`` integrated by the scheme's
quadrature.  Differential states, algebraic states (no continuity needed, but with Radau the
continuity of an algebraic component is consistent because τ_d = 1) and smooth controls are
all such polynomials; which is which is the caller's business (its equations).

Layout: variables and constraints are named :class:`Blocks`, arranged stage by stage
(``[x_0, u_0, x_1, u_1, ..., x_N]`` with ``x_k = X_k`` and ``u_k = U_k``; constraints
``[gap_0, initial, path_0, gap_1, path_1, ..., final]``, gap_k = X_{k+1} − p_k(1)), the order
fatrop's block structure needs and what IPOPT does not mind.  The NLP is an MX graph that calls
one SX interval function per phase through ``Function.map`` (no expand).
"""
from __future__ import annotations

from typing import Optional

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.methods.collocation.blocks import Blocks
from ocp.methods.collocation.coefficients import MAX_DERIVATIVE, Coefficients
from ocp.methods.collocation.dae import DAEProblem, Label, PhaseDAE  # noqa: F401 (re-exported)
from ocp.methods.collocation.functions import IntervalFunctions

def _fmt(label: Label, where: str) -> str:
    family, detail = label
    return f"{family}[{where}{', ' + detail if detail else ''}]"


class Transcription:
    """The NLP of a :class:`DAEProblem`: blocks, MX graph, structure, and sampling."""

    def __init__(self, problem: DAEProblem, scheme: str = "radau", degree: int = 3, ineq_tau_extra=(),
                 functions: Optional["IntervalFunctions"] = None):
        """``functions``: the per-phase interval Functions (and their derivatives) of an earlier
        transcription of the same phases on another mesh, reused (they do not depend on the mesh);
        default: new ones.  Either way :attr:`functions` holds them for the next mesh."""
        self.problem = problem
        self._extra = np.asarray(ineq_tau_extra, dtype=float)
        self.coef = Coefficients(scheme, degree)
        self.d = degree
        self.functions = functions if functions is not None else IntervalFunctions()
        self._mesh()
        self._parameters()
        self._declare()
        self._build()

    # ------------------------------------------------------------------ mesh
    def _mesh(self):
        t, phase_of, local = [self.problem.phases[0].t0], [], []
        for i, ph in enumerate(self.problem.phases):
            if abs(ph.t0 - t[-1]) > 1e-12 * max(1.0, abs(ph.t0)):
                raise ValueError(f"phase {ph.name!r} starts at {ph.t0} s, expected {t[-1]} s (phases must be contiguous)")
            edges = ph.mesh_edges
            t.extend(edges[1:])
            phase_of += [i] * ph.intervals
            local += list(range(ph.intervals))
        self.t_mesh = np.asarray(t)
        self.h = np.diff(self.t_mesh)
        self.phase_of = np.asarray(phase_of)
        self.local_k = np.asarray(local)
        self.N = len(self.h)
        # ineq are checked at the interval start, the collocation points and, if τ_d < 1, the end
        # (and at the caller's extra unit times, e.g. the output samples inside an interval)
        base = np.r_[0.0, self.coef.tau[1:], [] if self.coef.includes_end else [1.0]]
        extra = [x for x in self._extra if np.min(np.abs(base - x)) > 1e-9]
        self.ineq_tau = np.r_[base, extra]
        self.t_colloc = (self.t_mesh[:-1, None] + self.h[:, None] * self.coef.tau[None, 1:])
        self.signal_tau = np.r_[self.coef.tau[1:], self.ineq_tau]  # where an interval reads its signals

    # ------------------------------------------------------------------ parameters
    def _parameters(self):
        """The NLP's parameter vector: theta, the initial row's signals, then each phase's signals
        at its intervals' signal points (a (n_s · points, intervals) block, column by column)."""
        pb = self.problem
        self.n_theta = int(np.asarray(pb.theta).size)
        self.n_s0 = pb.initial.size1_in(2) if pb.initial is not None and pb.initial.n_in() == 4 else 0
        k = self.n_theta + self.n_s0
        self.signal_slices = []
        for ph in pb.phases:
            size = ph.n_signals * self.signal_tau.size * ph.intervals
            self.signal_slices.append(slice(k, k + size))
            k += size
        self.par = ca.MX.sym("par", k)

    def parameter_values(self, theta=None) -> np.ndarray:
        """Numeric parameter vector for ``theta`` (default: the problem's): the signals evaluated."""
        if theta is None:
            if getattr(self, "_par_values", None) is None:
                self._par_values = self.parameter_values(self.problem.theta)
            return self._par_values
        pb = self.problem
        theta = np.asarray(theta, float).ravel()
        out = [theta]
        if self.n_s0:
            out.append(np.asarray(pb.initial_signals(np.array([self.t_mesh[0]]), theta), float).ravel())
        for i, ph in enumerate(pb.phases):
            if not ph.n_signals:
                continue
            cols = np.flatnonzero(self.phase_of == i)
            t = (self.t_mesh[cols][:, None] + self.h[cols][:, None] * self.signal_tau[None, :]).ravel()
            S = np.asarray(ph.signals(t, theta), float)  # (n_s, intervals * points)
            out.append(S.reshape(ph.n_signals, cols.size, self.signal_tau.size).transpose(0, 2, 1).ravel(order="F"))
        return np.concatenate(out) if out else np.zeros(0)

    def parameter_jacobian(self, theta=None) -> np.ndarray:
        """∂(parameter vector)/∂theta at ``theta`` (default: the problem's): (n_par, n_theta), dense.

        The theta rows are the identity; the signal rows are the phases' signal derivatives."""
        pb = self.problem
        theta = np.asarray(pb.theta if theta is None else theta, float).ravel()
        k = theta.size
        out = np.zeros((self.par.numel(), k))
        out[:k] = np.eye(k)
        if not k:
            return out
        if self.n_s0 and pb.initial_signal_jacobian is not None:
            out[k:k + self.n_s0] = np.asarray(pb.initial_signal_jacobian(np.array([self.t_mesh[0]]), theta))[:, 0, :]
        for i, ph in enumerate(pb.phases):
            if not ph.n_signals or ph.signal_jacobian is None:
                continue
            cols = np.flatnonzero(self.phase_of == i)
            t = (self.t_mesh[cols][:, None] + self.h[cols][:, None] * self.signal_tau[None, :]).ravel()
            dS = np.asarray(ph.signal_jacobian(t, theta), float)  # (n_s, intervals * points, k)
            dS = dS.reshape(ph.n_signals, cols.size, self.signal_tau.size, k).transpose(0, 2, 1, 3)
            out[self.signal_slices[i]] = np.stack([dS[..., j].ravel(order="F") for j in range(k)], axis=1)
        return out

    def set_parameters(self, values=None, theta=None) -> None:
        """Make ``values`` (a whole parameter vector), or the one of ``theta``, the NLP's current
        parameters: what :attr:`bounds`, :meth:`fn` and the solvers use from now on (no new graph)."""
        if values is None:
            values = self.parameter_values(self.problem.theta if theta is None else theta)
        values = np.asarray(values, float).ravel()
        if values.size != self.par.numel():
            raise ValueError(f"parameters: expected {self.par.numel()} values, got {values.size}")
        self._par_values = values
        caches.forget(self, "fn")  # their Functions hold the old values

    def phase_parameters(self, i: int, par) -> tuple:
        """(S, theta) of phase ``i`` from the parameter vector ``par`` (one column of S per interval)."""
        ph = self.problem.phases[i]
        S = ca.reshape(par[self.signal_slices[i]], ph.n_signals * self.signal_tau.size, ph.intervals)
        return S, par[:self.n_theta]

    def initial_parameters(self, par) -> tuple:
        return par[self.n_theta:self.n_theta + self.n_s0], par[:self.n_theta]

    def fn(self, name: str, *outputs) -> ca.Function:
        """``name(w) -> outputs``: a Function of the unknowns alone, the parameters at their values
        (made once per name and output expressions until :meth:`set_parameters`)."""
        def make():
            F = ca.Function(f"{name}_wp", [self.w, self.par], list(outputs))
            w = ca.MX.sym("w", self.w.numel())
            res = F(w, ca.DM(self.parameter_values()))
            # the outputs are kept with it: their hashes (node addresses) stay theirs
            return ca.Function(name, [w], list(res) if isinstance(res, (list, tuple)) else [res]), outputs

        return caches.kept_on(self, "fn", (name, *(hash(o) for o in outputs)), make)[0]

    # ------------------------------------------------------------------ blocks
    def _declare(self):
        pb, n, d, N = self.problem, self.problem.n_p, self.d, self.N
        V = self.variables = Blocks("variables")
        lb = -np.inf if pb.p_lb is None else pb.p_lb
        ub = np.inf if pb.p_ub is None else pb.p_ub
        V.add("mesh", (n, N + 1), lb, ub, self._guess(self.t_mesh),
              describe=lambda r, c: f"{pb.p_labels[r]}(t={self.t_mesh[c]:.6g})")
        colloc_guess = self._guess(self.t_colloc.ravel()).reshape(n, N, d).transpose(0, 2, 1).reshape(n * d, N, order="F")
        V.add("colloc", (n * d, N), np.tile(np.broadcast_to(lb, (n,)), d), np.tile(np.broadcast_to(ub, (n,)), d),
              colloc_guess, describe=lambda r, c: f"{pb.p_labels[r % n]}(t={self.t_colloc[c, r // n]:.6g})")

        C = self.constraints = Blocks("constraints")
        C.add("continuity", (n, N), 0.0, 0.0, describe=lambda r, c: _fmt(("continuity", pb.p_labels[r]), self._where(c, None)))
        n_init = len(pb.initial_labels) if pb.initial is not None else 0
        n_final = len(pb.final_labels) if pb.final is not None else 0
        C.add("initial", (n_init, 1), 0.0, 0.0, describe=lambda r, c: _fmt(pb.initial_labels[r], f"t={self.t_mesh[0]:.6g}"))
        C.add("final", (n_final, 1), 0.0, 0.0, describe=lambda r, c: _fmt(pb.final_labels[r], f"t={self.t_mesh[-1]:.6g}"))
        self.path_rows = []
        for i, ph in enumerate(pb.phases):
            ne, ni = len(ph.eq_labels), len(ph.ineq_labels)
            rows = d * ne + len(self.ineq_tau) * ni
            lo = np.r_[np.zeros(d * ne), np.tile(np.asarray(ph.ineq_lb, float), len(self.ineq_tau))]
            hi = np.r_[np.zeros(d * ne), np.tile(np.asarray(ph.ineq_ub, float), len(self.ineq_tau))]
            C.add(f"path@{ph.name}", (rows, ph.intervals), lo, hi, describe=self._path_describer(i))
            self.path_rows.append(rows)
        pieces = []
        for k in range(N):
            pieces.append(("continuity", k))
            if k == 0:
                pieces.append(("initial", 0))
            pieces.append((f"path@{pb.phases[self.phase_of[k]].name}", int(self.local_k[k])))
        pieces.append(("final", 0))
        C.arrange(pieces)
        vp = []
        for k in range(N):
            vp += [("mesh", k), ("colloc", k)]
        vp.append(("mesh", N))
        V.arrange(vp)
        # fatrop's stage structure (nx, nu, ng per stage k = 0..N)
        self.structure = {
            "N": N, "nx": [n] * (N + 1), "nu": [n * d] * N + [0],
            "ng": [self.path_rows[self.phase_of[k]] + (n_init if k == 0 else 0) for k in range(N)] + [n_final],
        }

    def _where(self, col: int, j: Optional[int]) -> str:
        ph = self.problem.phases[self.phase_of[col]].name
        return f"phase={ph}, k={self.local_k[col]}" + ("" if j is None else f", j={j}")

    def _path_describer(self, i: int):
        ph, d = self.problem.phases[i], self.d
        ne = len(ph.eq_labels)
        offset = int(np.flatnonzero(self.phase_of == i)[0]) if ph.intervals else 0

        def describe(r, c):
            col = offset + c
            if r < d * ne:
                return _fmt(ph.eq_labels[r % ne], self._where(col, r // ne + 1))
            q = r - d * ne
            ni = len(ph.ineq_labels)
            return _fmt(ph.ineq_labels[q % ni], self._where(col, None) + f", tau={self.ineq_tau[q // ni]:.4g}")

        return describe

    def _guess(self, t: np.ndarray) -> np.ndarray:
        n = self.problem.n_p
        if self.problem.guess is None:
            return np.zeros((n, len(t)))
        g = np.asarray(self.problem.guess(np.asarray(t, float)), float)
        if g.shape != (n, len(t)):
            raise ValueError(f"guess: expected shape ({n}, {len(t)}), got {g.shape}")
        return g

    # ------------------------------------------------------------------ graph
    def interval_function(self, phase: PhaseDAE) -> ca.Function:
        """``interval(t_k, h, X_k, U_k, X_k+1) -> (gap, path, cost)`` of one phase (SX; built once
        per phase, scheme and evaluation points, shared with the transcriptions of :attr:`functions`)."""
        return self.functions.get(("interval", self._function_key(phase)), lambda: self._interval_function(phase))

    def _function_key(self, phase: PhaseDAE) -> tuple:
        """What a phase's interval Function depends on: not the mesh."""
        return (phase.name, phase.path, len(phase.eq_labels), self.coef.scheme, self.d, self.n_theta,
                self.ineq_tau.tobytes(), self.signal_tau.tobytes())

    def _interval_function(self, phase: PhaseDAE) -> ca.Function:
        n, d, coef = self.problem.n_p, self.d, self.coef
        tk, h = ca.SX.sym("t_k"), ca.SX.sym("h")
        X, U, Xn = ca.SX.sym("X", n), ca.SX.sym("U", n * d), ca.SX.sym("Xn", n)
        ns = phase.n_signals
        S, theta = ca.SX.sym("S", ns * self.signal_tau.size), ca.SX.sym("theta", self.n_theta)
        P = ca.horzcat(X, ca.reshape(U, n, d))

        def at(tau_basis):  # [p, dp, ddp, dddp] from basis rows (per unit τ) of orders 0..3
            return [ca.mtimes(P, ca.DM(tau_basis[r])) / h**r for r in range(MAX_DERIVATIVE + 1)]

        def path(t, vals, point):  # the point's signals and theta, when the path takes them
            if phase.path.n_in() == 5:
                return phase.path(t, *vals)
            return phase.path(t, *vals, S[point * ns:(point + 1) * ns], theta)

        eqs, ineqs, cost = [], [], 0
        for j in range(d):
            tj = tk + h * coef.tau[j + 1]
            vals = at([coef.derivative[r][j] for r in range(MAX_DERIVATIVE + 1)])
            e, _, c = path(tj, vals, j)
            eqs.append(e)
            cost = cost + h * coef.weights[j] * c
        for q, tau in enumerate(self.ineq_tau):
            vals = at([coef.basis([tau], r)[0] for r in range(MAX_DERIVATIVE + 1)])
            _, g, _ = path(tk + h * tau, vals, d + q)
            ineqs.append(g)
        gap = Xn - ca.mtimes(P, ca.DM(coef.end))
        out = ca.vertcat(*eqs, *ineqs)
        return ca.Function(f"interval_{phase.name}", [tk, h, X, U, Xn, S, theta], [gap, out, cost],
                           ["t_k", "h", "X", "U", "Xn", "S", "theta"], ["gap", "path", "cost"])

    def initial_rows(self, X0, par):
        """The initial rows at the first mesh point (``X0``: its values) with the parameters ``par``."""
        pb = self.problem
        if pb.initial.n_in() == 4:
            return pb.initial(self.t_mesh[0], X0, *self.initial_parameters(par))
        return pb.initial(self.t_mesh[0], X0)

    def _build(self):
        pb = self.problem
        w, v = self.variables.symbols("w")
        X, U = v["mesh"], v["colloc"]
        gaps, exprs, costs = [], {}, []
        for i, ph in enumerate(pb.phases):
            cols = np.flatnonzero(self.phase_of == i)
            a, b = int(cols[0]), int(cols[-1]) + 1
            F = self.interval_function(ph).map(ph.intervals, "serial")
            S, theta = self.phase_parameters(i, self.par)
            gap, path, cost = F(ca.DM(self.t_mesh[a:b]).T, ca.DM(self.h[a:b]).T, X[:, a:b], U[:, a:b],
                                X[:, a + 1:b + 1], S, theta)
            gaps.append(gap)
            exprs[f"path@{ph.name}"] = path
            costs.append(ca.sum2(cost))
        exprs["continuity"] = ca.horzcat(*gaps)
        t1 = self.t_mesh[-1]
        exprs["initial"] = self.initial_rows(X[:, 0], self.par) if pb.initial is not None else ca.MX(0, 1)
        exprs["final"] = pb.final(t1, X[:, -1]) if pb.final is not None else ca.MX(0, 1)
        self.w = w
        self.f = ca.sum1(ca.vertcat(*costs)) if costs else ca.MX(0)
        self.g = self.constraints.assemble(exprs)

    # ------------------------------------------------------------------ NLP
    @property
    def nlp(self) -> dict:
        return {"x": self.w, "p": self.par, "f": self.f, "g": self.g}

    @property
    def bounds(self) -> dict:
        return {"lbx": self.variables.lb, "ubx": self.variables.ub, "lbg": self.constraints.lb,
                "ubg": self.constraints.ub, "x0": self.variables.init, "p": self.parameter_values()}

    @property
    def square(self) -> bool:
        """True when the NLP is a square system of equations (no inequality rows, no objective terms)."""
        return self.variables.size == self.constraints.size and np.array_equal(self.constraints.lb, self.constraints.ub)

    # ------------------------------------------------------------------ sampling
    def interval_of(self, t) -> np.ndarray:
        """Interval index of each time; a mesh point belongs to the interval that ends there."""
        t = np.asarray(t, float)
        tol = 1e-9 * float(np.min(self.h))  # output grids and the mesh round differently
        i = np.searchsorted(self.t_mesh, t - tol, side="left") - 1
        return np.clip(i, 0, self.N - 1)

    def sample(self, w, t, order: int = 0) -> np.ndarray:
        """``order``-th time derivative of the polynomials at times ``t``: shape (n_p, len(t))."""
        t = np.atleast_1d(np.asarray(t, float))
        i = self.interval_of(t)
        return self.sample_at(w, i, (t - self.t_mesh[i]) / self.h[i], order)

    def sample_at(self, w, i, tau, order: int = 0) -> np.ndarray:
        """Same on interval(s) ``i`` at unit times ``tau`` (no boundary ambiguity)."""
        n, d = self.problem.n_p, self.d
        vals = self.variables.unpack(w)
        Xm, Uc = vals["mesh"], vals["colloc"]
        i = np.atleast_1d(np.asarray(i, dtype=np.int64))
        tau = np.broadcast_to(np.asarray(tau, float), i.shape)
        B = self.coef.basis(tau, order) / self.h[i][:, None] ** order  # (M, d+1)
        P = np.concatenate([Xm[:, i][:, :, None], Uc[:, i].reshape(n, d, -1, order="F").transpose(0, 2, 1)], axis=2)
        return np.einsum("nmj,mj->nm", P, B)
